"""Behaviour pins: the first 60 steps of one val episode per agent, with the noisy detector.

A change that moves any of them changes what the agents do: if that is intended, say so in the
commit and re-pin; a refactor must leave them alone. The pins are of search protocol v1 (the
paper-era tables') and of the default protocol (``DEFAULT_PINS``); both decide in fp32 on every
CPU (POLoNet's ``scorer.precision: fp32``). POLoNet's bf16 decisions (an opt-in) have their own
pin, checked where the CPU runs bf16 natively (emulated bf16 is slow and need not round the
same). ``precision=auto`` with the bf16 detection forced off must give the fp32 pin, so a bf16
machine checks the fallback other machines take.
"""

from __future__ import annotations

import pytest

from polo.episode import run_episode
from polo.testing import compose_config

EPISODE = "val_h20000_e000"
V1 = ["protocol=v1"]
PINS = {  # protocol v1
    "fbe": {"steps": 60, "final_pose": [5.48175, 2.122526, 3.018554],
        "explored_area": 40.495, "checked_area": 0.0, "path_length": 6.25},
    "polo_r": {"steps": 60, "final_pose": [6.222785, 4.986241, 2.494955],
        "explored_area": 30.9125, "checked_area": 0.0, "path_length": 8.0},
    "polonet": {"steps": 60, "final_pose": [5.921211, 5.057284, 0.924159],
        "explored_area": 33.615, "checked_area": 0.0, "path_length": 7.75},
    "max_coverage": {"steps": 60, "final_pose": [3.247772, 1.971518, 1.971357],
        "explored_area": 46.6575, "checked_area": 0.0, "path_length": 6.75},
}

DEFAULT_PINS = {  # the default protocol (v12), polonet_protocol_v6.pt; the same as
    # under v11: v12's goal-detection and STOP keys move none of these first 60 steps
    "fbe": {"steps": 60, "final_pose": [7.489419, 6.40982, -2.741032],
        "explored_area": 44.2275, "checked_area": 0.0, "path_length": 5.837498},
    "polo_r": {"steps": 60, "final_pose": [1.913658, 3.605133, 2.494955],
        "explored_area": 58.7625, "checked_area": 0.0, "path_length": 6.0},
    "polonet": {"steps": 60, "final_pose": [5.702516, 0.660948, -0.123038],
        "explored_area": 57.1, "checked_area": 0.0, "path_length": 6.248793},
    "max_coverage": {"steps": 60, "final_pose": [2.765531, 0.654723, 0.924159],
        "explored_area": 50.9775, "checked_area": 0.0, "path_length": 5.25},
    "polo_2d": {"steps": 60, "final_pose": [2.565386, 3.582993, 1.971357],
        "explored_area": 59.2325, "checked_area": 0.0, "path_length": 5.75},
}


# POLoNet deciding in bf16 (agent.scorer.precision=bf16, protocol v1), recorded on a CPU with AMX /
# AVX-512 BF16
BF16_PIN = {"steps": 60, "final_pose": [5.811993, 3.374957, -2.217433],
            "explored_area": 23.17, "checked_area": 0.0, "path_length": 7.25}


def _pinned_run(agent, tmp_path, extra=()):
    from hydra.utils import instantiate

    cfg = compose_config([f"agent={agent}", "detector=detic_like", *extra], tmp_path)
    sim = instantiate(cfg.sim)
    ep = sim.episodes("val", 1)[0]
    r = run_episode(sim=sim, detector=instantiate(cfg.detector), mapper=instantiate(cfg.mapper),
                    agent=instantiate(cfg.agent), episode=ep, max_steps=60,
                    checked_distance=cfg.runner.checked_distance)
    assert ep.episode_id == EPISODE
    return {"steps": r["steps"], "final_pose": [round(v, 6) for v in r["final_pose"]],
            "explored_area": round(r["explored_area"], 6),
            "checked_area": round(r["checked_area"], 6), "path_length": round(r["path_length"], 6)}


@pytest.mark.parametrize("agent", sorted(PINS))
def test_agent_behaviour_is_pinned(agent, tmp_path, monkeypatch):
    from polo.learning import precision

    # the default must not depend on the CPU: pretend this one runs bf16 natively
    monkeypatch.setattr(precision, "bf16_supported", lambda device="cpu": True)
    assert _pinned_run(agent, tmp_path, V1) == PINS[agent]


@pytest.mark.parametrize("agent", sorted(DEFAULT_PINS))
def test_agent_behaviour_under_the_default_protocol_is_pinned(agent, tmp_path, monkeypatch):
    from polo.learning import precision

    monkeypatch.setattr(precision, "bf16_supported", lambda device="cpu": True)
    assert _pinned_run(agent, tmp_path) == DEFAULT_PINS[agent]


def test_auto_precision_without_native_bf16_gives_the_fp32_decisions(tmp_path, monkeypatch):
    from polo.learning import precision

    monkeypatch.setattr(precision, "bf16_supported", lambda device="cpu": False)
    assert _pinned_run("polonet", tmp_path, [*V1, "agent.scorer.precision=auto"]) == PINS["polonet"]


def test_polonet_bf16_decisions_are_pinned(tmp_path):
    from polo.learning.precision import bf16_supported

    if not bf16_supported("cpu"):
        pytest.skip("this CPU has no native bf16 (AVX-512 BF16 / AMX): bf16 is emulated here")
    assert _pinned_run("polonet", tmp_path, [*V1, "agent.scorer.precision=bf16"]) == BF16_PIN
