"""Behaviour pins: the first 60 steps of one val episode per agent, with the noisy detector.

The values were recorded on commit 790bfa2 (before the issue-17 refactors) and reproduced on the
refactored code. A change that moves any of them changes what the agents do: if that is intended,
say so in the commit and re-pin; a refactor must leave them alone.
"""

from __future__ import annotations

import pytest

from polo.episode import run_episode
from polo.testing import compose_config

EPISODE = "val_h20000_e000"
PINS = {
    "fbe": {"steps": 60, "final_pose": [5.48175, 2.122526, 3.018554],
        "explored_area": 40.495, "checked_area": 0.0, "path_length": 6.25},
    "polo_r": {"steps": 60, "final_pose": [6.222785, 4.986241, 2.494955],
        "explored_area": 30.9125, "checked_area": 0.0, "path_length": 8.0},
    "polonet": {"steps": 60, "final_pose": [5.811993, 3.374957, -2.217433],
        "explored_area": 23.17, "checked_area": 0.0, "path_length": 7.25},
    "max_coverage": {"steps": 60, "final_pose": [3.247772, 1.971518, 1.971357],
        "explored_area": 46.6575, "checked_area": 0.0, "path_length": 6.75},
}


@pytest.mark.parametrize("agent", sorted(PINS))
def test_agent_behaviour_is_pinned(agent, tmp_path):
    from hydra.utils import instantiate

    cfg = compose_config([f"agent={agent}", "detector=detic_like"], tmp_path)
    sim = instantiate(cfg.sim)
    ep = sim.episodes("val", 1)[0]
    r = run_episode(sim=sim, detector=instantiate(cfg.detector), mapper=instantiate(cfg.mapper),
                    agent=instantiate(cfg.agent), episode=ep, max_steps=60,
                    checked_distance=cfg.runner.checked_distance)
    pin = PINS[agent]
    assert ep.episode_id == EPISODE
    got = {"steps": r["steps"], "final_pose": [round(v, 6) for v in r["final_pose"]],
           "explored_area": round(r["explored_area"], 6),
           "checked_area": round(r["checked_area"], 6), "path_length": round(r["path_length"], 6)}
    assert got == pin
