"""Behaviour cloning + PPO of the recurrent RL baseline: :mod:`polo.rl.bc` on synthetic
demonstrations, and ``runner=train_rl`` cloning ``runner=demos`` output, warming up the critic,
fine-tuning with PPO and resuming."""

from __future__ import annotations

import json
import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from polo.errors import ConfigError
from polo.rl.bc import BCParams, actor_parameters, behaviour_clone, select_episodes, split_episodes
from polo.rl.obs import ObsSpec, observation_space
from polo.testing import make
from polo.types import Action

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("MUJOCO_GL", "egl")

SPEC = ObsSpec(max_steps=50)
PARAMS = dict(epochs=30, learning_rate=3e-3, batch_episodes=8, seq_len=16, stop_weight=5.0,
              val_fraction=0.0, failed="skip", max_grad_norm=1.0)


class _Spaces(gym.Env):
    """An env with the policy's spaces only (builds a model; never stepped)."""

    observation_space = observation_space(SPEC)
    action_space = gym.spaces.Discrete(len(Action))


def _policy(seed: int = 0):
    from sb3_contrib import RecurrentPPO

    from polo.rl.policy import policy_kwargs

    model = RecurrentPPO("MultiInputLstmPolicy", _Spaces(), n_steps=16, batch_size=16, seed=seed,
                         policy_kwargs=policy_kwargs("recurrent_ppo", 32), device="cpu")
    return model.policy


def _memory_demo(rng, i: int, success: bool = True) -> dict:
    """An episode whose expert needs memory: a cue appears in the state at step 0 only (the
    'collided' feature is +1 or 0), and the expert turns left (cue) or right (no cue) at every
    later step until its final STOP."""
    t = int(rng.integers(12, 30))
    cue = bool(rng.integers(2))
    state = np.zeros((t, SPEC.state_size), dtype=np.float32)
    state[:, 4] = np.arange(t) / SPEC.max_steps
    state[0, 5] = 1.0 if cue else 0.0
    action = np.full(t, int(Action.TURN_LEFT if cue else Action.TURN_RIGHT), dtype=np.int64)
    action[0] = int(Action.MOVE_FORWARD)
    action[-1] = int(Action.STOP)
    state[-1, 6] = 1.0  # the goal score peaks where the expert stops
    image = np.zeros((t, 2, SPEC.height, SPEC.width), dtype=np.float32)
    return {"image": image, "state": state, "action": action, "steps": t, "success": success,
            "expert": "synthetic", "episode_id": f"e{i:03d}", "obs_spec": SPEC.to_dict()}


def test_cloning_learns_a_behaviour_that_needs_memory():
    """Only an LSTM that carries the step-0 cue through the episode can act right at later steps;
    cloning reaches it, and the STOP at the goal is recalled."""
    from polo.rl.bc import evaluate

    rng = np.random.default_rng(0)
    demos = [_memory_demo(rng, i) for i in range(48)]
    policy = _policy()
    params = BCParams(**PARAMS)
    episodes = select_episodes(demos, "skip")
    before = evaluate(policy, episodes, params)
    rows = []
    summary = behaviour_clone(policy, demos, params, seed=0, on_epoch=rows.append)
    after = evaluate(policy, episodes, params)
    assert len(rows) == params.epochs and summary["bc_episodes"] == 48
    assert before["accuracy"] < 0.6
    assert after["accuracy"] > 0.95, after
    assert after["stop_recall"] == 1.0 and after["false_stop_rate"] < 0.02
    assert rows[-1]["bc/train_loss"] < 0.2 * rows[0]["bc/train_loss"]


def test_cloning_trains_the_actor_only():
    import torch

    rng = np.random.default_rng(1)
    policy = _policy()
    actor = {id(p) for p in actor_parameters(policy)}
    critic = {n: p.detach().clone() for n, p in policy.named_parameters() if id(p) not in actor}
    assert critic and any("lstm_critic" in n for n in critic)
    behaviour_clone(policy, [_memory_demo(rng, i) for i in range(8)],
                    BCParams(**{**PARAMS, "epochs": 2}), seed=0)
    for name, p in policy.named_parameters():
        if name in critic:
            assert torch.equal(p, critic[name]), name


def test_failed_demonstrations_are_skipped_or_cloned_without_their_stop():
    rng = np.random.default_rng(2)
    good, bad = _memory_demo(rng, 0), _memory_demo(rng, 1, success=False)
    assert [d["episode_id"] for d in select_episodes([good, bad], "skip")] == ["e000"]
    both = select_episodes([good, bad], "no_stop")
    assert [d["episode_id"] for d in both] == ["e000", "e001"]
    assert both[0]["weight_mask"].all()
    assert both[1]["weight_mask"][-1] == 0 and both[1]["weight_mask"][:-1].all()
    light = select_episodes([good, bad], "no_stop", failed_weight=0.25)
    np.testing.assert_array_equal(light[0]["weight_mask"], both[0]["weight_mask"])
    np.testing.assert_array_equal(light[1]["weight_mask"], 0.25 * both[1]["weight_mask"])
    with pytest.raises(ConfigError, match="runner.bc.failed_weight"):
        BCParams(epochs=1, learning_rate=1e-3, batch_episodes=1, seq_len=8, stop_weight=1.0,
                 val_fraction=0.0, failed="no_stop", max_grad_norm=1.0, failed_weight=0.0)


def test_split_is_stable_and_keeps_training_episodes():
    rng = np.random.default_rng(3)
    demos = [_memory_demo(rng, i) for i in range(40)]
    a, b = split_episodes(demos, 0.25)
    a2, b2 = split_episodes(list(reversed(demos)), 0.25)
    assert {d["episode_id"] for d in b} == {d["episode_id"] for d in b2}
    assert 0 < len(b) < 40 and len(a) + len(b) == 40
    with pytest.raises(ConfigError, match="val_fraction"):
        BCParams(**{**PARAMS, "val_fraction": 0.95})
    with pytest.raises(ConfigError, match="runner.bc.failed"):
        BCParams(**{**PARAMS, "failed": "all"})


# -- the runner: cloning runner=demos output, then PPO ---------------------------------------------
SMALL = dict(n_envs=1, vec_env="dummy", episodes=2, max_steps=40, n_steps=32, batch_size=32,
             n_epochs=1, checkpoint_every=64, eval_episodes=1, eval_every=64, progress=False)


@pytest.fixture(scope="module")
def demos_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos")
    make("runner", ["runner=demos", "runner.experts=[fbe]"], output_dir=str(out), episodes=2,
         max_steps=25, obs_max_steps=40, progress=False).run()
    return out / "demos"


def _train(out, demos, **kw):
    bc = {"demos_dir": str(demos), "epochs": 2, "val_fraction": 0.0, "failed": "no_stop"}
    return make("runner", ["runner=train_rl"], output_dir=str(out),
                **{**SMALL, "bc": {**_bc_defaults(), **bc}, **kw})


def _bc_defaults() -> dict:
    from omegaconf import OmegaConf

    from polo.testing import compose_config

    cfg = compose_config(["runner=train_rl"])
    return OmegaConf.to_container(cfg.runner.bc, resolve=True)


@pytest.fixture(scope="module")
def bc_ppo(tmp_path_factory, demos_dir):
    out = tmp_path_factory.mktemp("bc_ppo")
    summary = _train(out, demos_dir, total_timesteps=128, critic_warmup_steps=64).run()
    return out, summary


def test_bc_then_ppo_end_to_end(bc_ppo):
    out, summary = bc_ppo
    rows = [json.loads(x) for x in (out / "train_log.jsonl").read_text().splitlines()]
    phases = [r["phase"] for r in rows]
    assert phases[:3] == ["bc_epoch", "bc_epoch", "bc"]
    bc = rows[2]
    assert bc["bc_demo_env_steps"] > 0 and bc["eval/episodes"] == 1
    ppo = [r for r in rows if r["phase"] == "ppo"]
    assert [r["timesteps"] for r in ppo] == [32, 64, 96, 128]
    assert [r["actor_frozen"] for r in ppo] == [True, True, False, False]
    assert all(r["env_steps"] == bc["bc_demo_env_steps"] + r["timesteps"] for r in ppo)
    assert sum(r.get("eval/success") is not None for r in ppo) == 2  # at 64 and 128
    assert summary["timesteps"] == 128 and summary["bc_demo_env_steps"] == bc["bc_demo_env_steps"]
    assert (out / "checkpoints" / "bc.zip").is_file() and (out / "training_curve.png").is_file()


def test_critic_warm_up_leaves_the_cloned_actor_unchanged(bc_ppo, demos_dir, tmp_path):
    """During the warm-up PPO moves only the critic: the actor after 64 warm-up timesteps equals
    the cloned one."""
    import torch

    from polo.rl.bc import actor_parameters
    from polo.rl.policy import load_policy

    out, _ = bc_ppo
    cloned, _ = load_policy(out / "checkpoints" / "bc.zip")
    warm = tmp_path / "warm"
    (warm / "checkpoints").mkdir(parents=True)
    (warm / "checkpoints" / "bc.zip").write_bytes((out / "checkpoints" / "bc.zip").read_bytes())
    _train(warm, demos_dir, total_timesteps=64, critic_warmup_steps=64, eval_episodes=0).run()
    after, _ = load_policy(warm / "checkpoints" / "ppo_64.zip")
    for a, b in zip(actor_parameters(cloned.policy), actor_parameters(after.policy), strict=True):
        assert torch.equal(a, b)
    moved = [not torch.equal(a, b) for a, b in zip(cloned.policy.lstm_critic.parameters(),
                                                    after.policy.lstm_critic.parameters(),
                                                    strict=True)]
    assert any(moved)


def test_resume_skips_cloning_and_continues_ppo(bc_ppo, demos_dir):
    out, _ = bc_ppo
    log = (out / "train_log.jsonl").read_text().splitlines()
    n_bc = sum(json.loads(x)["phase"] == "bc_epoch" for x in log)
    summary = _train(out, demos_dir, total_timesteps=192, critic_warmup_steps=64).run()
    rows = [json.loads(x) for x in (out / "train_log.jsonl").read_text().splitlines()]
    assert sum(r["phase"] == "bc_epoch" for r in rows) == n_bc  # not cloned again
    assert summary["timesteps"] == 192
    assert [r["timesteps"] for r in rows if r["phase"] == "ppo"][-2:] == [160, 192]


def test_demos_recorded_with_another_observation_are_refused(demos_dir, tmp_path):
    with pytest.raises(ConfigError, match="runner.bc.demos_dir.*recorded with"):
        _train(tmp_path, demos_dir, total_timesteps=32, max_steps=41).run()


def test_cloning_needs_the_recurrent_policy_and_known_keys(demos_dir, tmp_path):
    with pytest.raises(ConfigError, match="runner.bc.demos_dir.*recurrent_ppo"):
        _train(tmp_path, demos_dir, algo="ppo")
    with pytest.raises(ConfigError, match="runner.bc.epoch"):
        make("runner", ["runner=train_rl"], output_dir=str(tmp_path), bc={"epoch": 3})


def test_resume_from_a_committed_policy_continues_its_training(bc_ppo, demos_dir, tmp_path):
    """``runner.resume_from``: an empty run dir starts from a policy zip and the log beside it
    (how training continues from the committed policy on a fresh machine)."""
    from polo.errors import CheckpointError

    out, _ = bc_ppo
    shipped = tmp_path / "assets"
    shipped.mkdir()
    (shipped / "policy.zip").write_bytes((out / "policy.zip").read_bytes())
    (shipped / "train_log.jsonl").write_text((out / "train_log.jsonl").read_text())
    done = json.loads((out / "train_summary.json").read_text())["timesteps"]
    run = tmp_path / "run"
    summary = _train(run, demos_dir, total_timesteps=done + 32, eval_episodes=0,
                     resume_from=str(shipped / "policy.zip")).run()
    assert summary["timesteps"] == done + 32
    rows = [json.loads(x) for x in (run / "train_log.jsonl").read_text().splitlines()]
    shipped_rows = [json.loads(x) for x in (shipped / "train_log.jsonl").read_text().splitlines()]
    n_bc = sum(r["phase"] == "bc_epoch" for r in shipped_rows)
    assert n_bc > 0 and sum(r["phase"] == "bc_epoch" for r in rows) == n_bc  # not cloned again
    assert [r["timesteps"] for r in rows if r["phase"] == "ppo"][-1] == done + 32
    assert sum(r["phase"] == "bc" for r in rows) == 1  # the shipped log came along
    with pytest.raises(CheckpointError, match="runner.resume_from.*not found"):
        _train(tmp_path / "x", demos_dir, resume_from=str(tmp_path / "nope.zip"))


def test_cloning_only_with_zero_ppo_timesteps(demos_dir, tmp_path):
    summary = _train(tmp_path, demos_dir, total_timesteps=0, eval_episodes=0).run()
    rows = [json.loads(x) for x in (tmp_path / "train_log.jsonl").read_text().splitlines()]
    assert summary["timesteps"] == 0 and {r["phase"] for r in rows} == {"bc_epoch", "bc"}
    assert (tmp_path / "policy.zip").is_file() and (tmp_path / "checkpoints" / "bc.zip").is_file()


def test_ppo_stop_bc_keeps_the_cloned_stop_head_and_never_samples_stop(bc_ppo, demos_dir,
                                                                        tmp_path):
    """``runner.ppo_stop=bc``: PPO's rollouts never call STOP (every training episode runs to
    the horizon), the saved files hold the cloned STOP logit (its bias exactly, unmasked), and
    the rest of the actor is trained."""
    import torch

    from polo.rl.policy import load_policy
    from polo.types import Action

    out, _ = bc_ppo
    cloned, _ = load_policy(out / "checkpoints" / "bc.zip")
    run = tmp_path / "stop_bc"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "bc.zip").write_bytes((out / "checkpoints" / "bc.zip").read_bytes())
    _train(run, demos_dir, total_timesteps=128, critic_warmup_steps=32, ppo_stop="bc",
           learning_rate=1e-2, eval_episodes=0).run()
    rows = [json.loads(x) for x in (run / "train_log.jsonl").read_text().splitlines()]
    lens = [r["train/ep_len_mean"] for r in rows if r.get("train/ep_len_mean") is not None]
    assert lens and all(v == SMALL["max_steps"] for v in lens)  # no STOP: truncated episodes
    after, _ = load_policy(run / "policy.zip")
    stop = int(Action.STOP)
    b0, b1 = cloned.policy.action_net.bias, after.policy.action_net.bias
    assert abs(float((b1[stop] - b0[stop]).detach())) < 1e-3  # restored, not left 50 below
    assert not torch.equal(torch.cat([b0[:stop], b0[stop + 1:]]),
                           torch.cat([b1[:stop], b1[stop + 1:]]))  # the other actions trained
    with pytest.raises(ConfigError, match="runner.ppo_stop"):
        _train(tmp_path / "bad", demos_dir, ppo_stop="never")
