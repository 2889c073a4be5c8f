"""RL baseline: env contract, reward, training runner, checkpoints, ``agent=rl``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from polo.errors import CheckpointError, ConfigError
from polo.rl.obs import DEFAULT_GOAL_CATEGORIES, ObsSpec, build_observation, downsample
from polo.testing import config_node, env_params, make, make_sim
from polo.types import Action, Detection, Observation, Percept, Pose, Task

ROOT = Path(__file__).resolve().parent.parent

os.environ.setdefault("MUJOCO_GL", "egl")
sim_mod = pytest.importorskip("polo.sim.mujoco_sim", reason="simulator not available yet")
det_mod = pytest.importorskip("polo.perception.detector", reason="detector not available yet")
if not (ROOT / "conf" / "sim" / "mujoco_house.yaml").exists():
    pytest.skip("conf/sim/mujoco_house.yaml not available yet", allow_module_level=True)

SMALL_ENV = {"episodes": 2, "max_steps": 30}


def train_rl(**kw):
    """The runner of ``runner=train_rl`` with ``kw`` replaced."""
    return make("runner", ["runner=train_rl"], **kw)


@pytest.fixture(scope="module")
def components():
    """``make_sim`` / ``make_detector``: factories of the real sim/detector configs, made as the
    training runner makes them."""
    from polo.config import env_components

    return env_components(config_node("sim"), config_node("detector"))


@pytest.fixture(scope="module")
def env(components):
    from polo.rl.env import ObjectNavEnv

    e = ObjectNavEnv(**components, **env_params(**SMALL_ENV))
    yield e
    e.close()


# -- observation -------------------------------------------------------------------------------
def test_downsample_keeps_small_detections_and_normalises_depth():
    s = np.zeros((160, 120), np.float32)
    s[77, 33] = 0.8  # a one-pixel detection
    out = downsample(s, 32, 24, reduce="max")
    assert out.shape == (32, 24) and out.max() == pytest.approx(0.8)
    depth = np.full((160, 120), np.inf, np.float32)
    depth[:80] = 5.0
    obs = Observation(
        depth=depth, instance_ids=np.full((160, 120), -1, np.int32), pose=Pose(1.0, 2.0, 0.5)
    )
    o = build_observation(
        ObsSpec(), obs, Detection(s, s), start=Pose(1.0, 2.0, 0.5), step=0, goal_category="cup"
    )
    assert o["image"].dtype == np.float32 and o["image"].shape == (2, 32, 24)
    assert np.allclose(o["image"][0, :16], 0.5) and np.allclose(o["image"][0, 16:], 1.0)
    assert o["state"][:4] == pytest.approx([0, 0, 0, 1])  # at the start, facing its heading
    assert o["state"][7 + DEFAULT_GOAL_CATEGORIES.index("cup")] == 1.0


def test_receptacle_channel_is_the_binned_receptacle_score():
    """``ObsSpec.receptacle`` adds the detector's receptacle score as image channel 2 (max-binned
    like the goal score); old specs without the field load as two-channel ones."""
    from polo.rl.obs import observation_space

    goal, recp = np.zeros((160, 120), np.float32), np.zeros((160, 120), np.float32)
    goal[10, 10], recp[100:140, 60:100] = 0.9, 0.6
    obs = Observation(depth=np.full((160, 120), 3.0, np.float32),
                      instance_ids=np.full((160, 120), -1, np.int32), pose=Pose(0.0, 0.0, 0.0))
    spec = ObsSpec(receptacle=True)
    o = build_observation(spec, obs, Detection(goal, recp), start=Pose(0.0, 0.0, 0.0), step=0,
                          goal_category="cup")
    assert spec.channels == 3 and o["image"].shape == (3, 32, 24)
    assert observation_space(spec)["image"].shape == (3, 32, 24)
    assert observation_space(spec).contains(o)
    np.testing.assert_allclose(o["image"][2], downsample(recp, 32, 24, reduce="max"))
    np.testing.assert_allclose(o["image"][1], downsample(goal, 32, 24, reduce="max"))
    assert o["image"][2].max() == pytest.approx(0.6) and o["image"][2, :16].max() == 0.0
    two = build_observation(ObsSpec(), obs, Detection(goal, recp), start=Pose(0.0, 0.0, 0.0),
                            step=0, goal_category="cup")
    np.testing.assert_array_equal(two["image"], o["image"][:2])
    old = {k: v for k, v in spec.to_dict().items() if k != "receptacle"}
    assert ObsSpec.from_dict(old).channels == 2 and ObsSpec.from_dict(spec.to_dict()) == spec


def test_goal_categories_match_the_simulator():
    from polo.sim.catalogue import OBJECT_CATEGORIES

    assert tuple(OBJECT_CATEGORIES) == DEFAULT_GOAL_CATEGORIES


# -- environment -------------------------------------------------------------------------------
def test_env_passes_gymnasium_checker(env):
    from gymnasium.utils.env_checker import check_env

    check_env(env, skip_render_check=True)


def test_registered_id_builds_from_factories(components):
    import gymnasium as gym

    import polo.rl  # noqa: F401 - registers the id

    e = gym.make("polo/ObjectNav-v0", **components, **env_params(**SMALL_ENV))
    obs, info = e.reset(seed=3)
    assert e.observation_space.contains(obs) and info["distance_to_goal"] >= 3.0 - 0.1
    e.close()


def test_the_registered_id_needs_no_argument_and_observes_as_the_shipped_policy():
    """``import polo`` is enough; defaults are the project's sim, detector and train_rl pool, and
    the observation is the shipped policy's, so the policy file predicts on it as it is."""
    import subprocess

    code = (
        "import gymnasium as gym, polo\n"
        "from sb3_contrib import RecurrentPPO\n"
        "from polo.rl.policy import DEFAULT_POLICY\n"
        "env = gym.make('polo/ObjectNav-v0', episodes=2)\n"
        "obs, _ = env.reset(seed=0)\n"
        "model = RecurrentPPO.load(DEFAULT_POLICY)\n"
        "assert env.observation_space == model.observation_space\n"
        "action, _ = model.predict(obs, deterministic=True)\n"
        "print('ok', env.step(int(action))[1])\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       timeout=300, env={**os.environ, "MUJOCO_GL": "egl"})
    assert r.returncode == 0 and r.stdout.startswith("ok"), r.stderr[-2000:]


def test_factories_pickle_and_build_the_configured_components(components):
    """What a subprocess worker receives: plain-data factories of the configured classes."""
    import pickle

    from polo.perception.detector import DeticLikeDetector
    from polo.sim.mujoco_sim import MujocoHouseSim

    assert set(components) == {"make_sim", "make_detector"}
    factories = pickle.loads(pickle.dumps(components))
    sim = factories["make_sim"]()
    assert isinstance(sim, MujocoHouseSim) and sim.camera == make_sim().camera
    assert isinstance(factories["make_detector"](), DeticLikeDetector)
    sim.close()


def test_env_needs_one_simulator_and_one_detector(components):
    from polo.rl.env import ObjectNavEnv

    with pytest.raises(ConfigError, match="make_sim"):
        ObjectNavEnv(make_detector=components["make_detector"], **env_params())
    with pytest.raises(ConfigError, match="make_detector"):
        ObjectNavEnv(**components, detector=make("detector"), **env_params())


def test_reward_is_geodesic_progress_minus_slack(env):
    _, info = env.reset(seed=0)
    d = info["distance_to_goal"]
    for action in (Action.MOVE_FORWARD, Action.TURN_LEFT, Action.MOVE_FORWARD):
        _, r, term, trunc, info = env.step(action)
        assert r == pytest.approx(d - info["distance_to_goal"] - env.slack_reward, abs=1e-9)
        assert not term and not trunc
        d = info["distance_to_goal"]
    # far from the goal: no bonus, and the slack of the 26 skipped steps is charged
    _, r, term, _, info = env.step(Action.STOP)
    assert term and not info["success"]
    assert r == pytest.approx(-env.slack_reward * (1 + env.max_steps - 4))


def test_env_truncates_at_max_steps(env):
    env.reset(seed=1)
    for i in range(env.max_steps):
        _, _, term, trunc, _ = env.step(Action.TURN_LEFT)
        assert not term and trunc == (i == env.max_steps - 1)


def _oracle_walk(env, limit: int = 600) -> bool:
    """Descend the ground-truth geodesic field (as the oracle does); True once in the success
    region (greedy descent can get stuck at a corner: False)."""
    from polo.planning.follower import choose_action

    sim = env.sim
    turn_deg = float(np.degrees(sim.turn))
    for _ in range(limit):
        if sim.in_success_region(sim.pose):
            return True
        t = sim.truth
        a, _ = choose_action(t.geodesic, t.grid, sim.pose, step=sim.forward_step, turn_deg=turn_deg)
        if a == Action.STOP:
            return False
        env.step(a)
    return False


def test_successful_stop_earns_the_bonus():
    from polo.rl.env import ObjectNavEnv

    env = ObjectNavEnv(sim=make_sim(), detector=make("detector"),  # instances, not factories
                       **env_params(episodes=6, max_steps=2000))
    for ep in env.pool:
        env.reset(seed=0, options={"episode": ep})
        if _oracle_walk(env):
            break
    else:
        pytest.fail("the oracle reached no success region in 6 episodes")
    _, r, term, _, info = env.step(Action.STOP)
    env.close()
    assert term and info["success"] and r == pytest.approx(2.5 - env.slack_reward)


def test_bad_env_params_name_the_key(components):
    from polo.rl.env import ObjectNavEnv

    with pytest.raises(ConfigError, match="runner.max_steps"):
        ObjectNavEnv(**components, **env_params(max_steps=0))
    with pytest.raises(ConfigError, match="runner.slack_rewrad: unknown key"):
        ObjectNavEnv(**components, **env_params(slack_rewrad=0.1))


# -- training, checkpoints, agent --------------------------------------------------------------
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A few hundred PPO timesteps through the runner (the sim and detector of its config), two
    subprocess workers."""
    out = tmp_path_factory.mktemp("train_rl")
    kw = dict(
        output_dir=str(out),
        n_envs=2,
        episodes=2,
        max_steps=40,
        n_steps=64,
        batch_size=64,
        n_epochs=2,
        checkpoint_every=128,
        eval_episodes=0,
        progress=False,
    )
    first = train_rl(total_timesteps=256, **kw).run()
    return out, kw, first


def test_training_runner_writes_policy_log_and_checkpoints(trained):
    out, _, summary = trained
    assert summary["timesteps"] == 256
    assert (out / "policy.zip").is_file() and (out / "training_curve.png").is_file()
    rows = [json.loads(line) for line in (out / "train_log.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in rows] == [128, 256]
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["ppo_128.zip", "ppo_256.zip"]


def test_training_resumes_from_latest_checkpoint(trained):
    out, kw, _ = trained
    with pytest.raises(ConfigError, match="runner.resume"):
        train_rl(total_timesteps=384, **{**kw, "resume": False}).run()
    summary = train_rl(total_timesteps=384, **kw).run()
    assert summary["timesteps"] == 384
    rows = [json.loads(line) for line in (out / "train_log.jsonl").read_text().splitlines()]
    assert [r["timesteps"] for r in rows] == [128, 256, 384]


def test_runner_validates_params(tmp_path):
    with pytest.raises(ConfigError, match="runner.batch_size"):
        train_rl(output_dir=str(tmp_path), n_envs=2, n_steps=16, batch_size=64)
    with pytest.raises(ConfigError, match="runner.vec_env"):
        train_rl(output_dir=str(tmp_path), vec_env="threads")
    with pytest.raises(ConfigError, match="runner.sim: n_envs > 1"):
        train_rl(output_dir=str(tmp_path), n_envs=2, sim=make_sim())


def test_checkpoint_round_trip_and_agent_matches_env(trained, components):
    """The saved (recurrent) policy reloads with the same actions, and the agent rebuilds exactly
    the environment's observation from its percepts and carries the LSTM state as SB3 does."""
    from polo.rl.env import ObjectNavEnv
    from polo.rl.policy import load_policy

    out, _, _ = trained
    model, spec = load_policy(out / "checkpoints" / "ppo_256.zip")
    agent = make("agent", ["agent=rl"], policy_path=str(out / "checkpoints" / "ppo_256.zip"),
                 deterministic=True)
    env = ObjectNavEnv(**components, obs_spec=spec, **env_params(**SMALL_ENV))
    obs, _ = env.reset(seed=5)
    agent.reset(Task(env.episode.goal_category, env.episode.receptacle_category), env.sim.camera)
    assert agent.recurrent
    state, start = None, np.ones(1, dtype=bool)
    for _ in range(20):
        percept = Percept(obs=env.last_observation, detection=env.last_detection)
        mine = agent.observation(percept)
        for key in obs:
            np.testing.assert_array_equal(mine[key], obs[key])
        expected, state = model.predict({k: v[None] for k, v in obs.items()}, state=state,
                                        episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        action = agent.act(percept)
        assert action == int(expected[0])
        if action == Action.STOP:
            break
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            break
    env.close()


def test_missing_or_corrupt_policy_raises_checkpoint_error(tmp_path):

    with pytest.raises(CheckpointError, match="not found.*runner=train_rl"):
        make("agent", ["agent=rl"], policy_path=str(tmp_path / "nope.zip"))
    bad = tmp_path / "policy.zip"
    bad.write_bytes(b"PK\x03\x04 definitely not a policy")
    with pytest.raises(CheckpointError, match=r"corrupt RL policy .*policy\.zip"):
        make("agent", ["agent=rl"], policy_path=str(bad))


def _run_py(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "run.py", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_agent_rl_runs_an_episode_through_run_py(tmp_path):
    from polo.rl.policy import DEFAULT_POLICY

    if not Path(DEFAULT_POLICY).is_file():
        pytest.fail(f"the packaged policy {DEFAULT_POLICY} is missing")
    res = _run_py(
        "agent=rl",
        "runner.episodes=1",
        "runner.max_steps=30",
        "runner.progress=false",
        f"hydra.run.dir={tmp_path}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    rec = json.loads((tmp_path / "episodes.jsonl").read_text().splitlines()[0])
    assert rec["agent"] == "rl" and 1 <= rec["steps"] <= 30
    assert (tmp_path / "summary.json").is_file()


def test_run_py_reports_a_corrupt_policy_in_one_line(tmp_path):
    bad = tmp_path / "broken.zip"
    bad.write_text("not a zip")
    res = _run_py(
        "agent=rl",
        f"agent.policy_path={bad}",
        "runner.episodes=1",
        f"hydra.run.dir={tmp_path / 'run'}",
        timeout=60,
    )
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "broken.zip" in lines[0] and "runner=train_rl" in lines[0]
