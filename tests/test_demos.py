"""Expert demonstrations for the RL baseline: ``runner=demos`` and
:func:`polo.rl.demos.load_demos`."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from polo.errors import ConfigError, DataFileError
from polo.testing import config_node, make
from polo.types import Action

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("polo.sim.mujoco_sim", reason="simulator not available yet")

SMALL = {"episodes": 2, "max_steps": 25, "progress": False}


def demos_runner(output_dir, **kw):
    return make("runner", ["runner=demos"], output_dir=str(output_dir), **{**SMALL, **kw})


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos_a")
    runner = demos_runner(out)
    summary = runner.run()
    return runner, out, summary


def test_files_shapes_actions_and_summary(first_run):
    from polo.rl.demos import demo_files, read_demo
    from polo.rl.obs import observation_space

    runner, out, summary = first_run
    files = demo_files(out / "demos")
    assert {f.parent.name for f in files} == {"fbe", "polo_r"} and len(files) == 4
    space = observation_space(runner.spec)
    with np.load(files[0]) as z:
        assert z["image"].dtype == np.uint8 and z["state"].dtype == np.float32
        assert z["action"].dtype == np.int8
    for f in files:
        d = read_demo(f)
        t = d["steps"]
        assert 1 <= t <= SMALL["max_steps"]
        assert d["image"].shape == (t, *space["image"].shape)
        assert d["state"].shape == (t, *space["state"].shape)
        pairs = zip(d["image"], d["state"], strict=True)
        assert all(space.contains({"image": i, "state": s}) for i, s in pairs)
        assert set(d["action"].tolist()) <= {int(a) for a in Action}
        assert d["expert"] == f.parent.name and d["goal_category"]
    for s in summary["experts"].values():
        assert s["episodes"] == 2 and s["steps"] >= 2 and s["bytes"] > 0
    assert (out / "summary.json").exists()


def test_resume_skips_and_rerun_is_byte_identical(first_run, tmp_path):
    from polo.rl.demos import demo_files

    runner, out, _ = first_run
    before = {f: f.stat().st_mtime_ns for f in demo_files(out / "demos")}
    again = demos_runner(out).run()
    assert all(s["new_episodes"] == 0 for s in again["experts"].values())
    assert {f: f.stat().st_mtime_ns for f in demo_files(out / "demos")} == before
    fresh = demos_runner(tmp_path).run()
    assert all(s["new_episodes"] == 2 for s in fresh["experts"].values())
    a = {f.relative_to(out): f.read_bytes() for f in demo_files(out / "demos")}
    b = {f.relative_to(tmp_path): f.read_bytes() for f in demo_files(tmp_path / "demos")}
    assert a == b


def test_load_demos_round_trip_and_errors(first_run, tmp_path):
    from polo.rl.demos import load_demos, read_demo, write_demo

    _, out, _ = first_run
    eps = load_demos(out / "demos", only_success=False)
    assert len(eps) == 4
    ok = load_demos(out / "demos")
    assert all(e["success"] for e in ok) and len(ok) <= 4
    e = eps[0]
    assert e["image"].dtype == np.float32 and e["image"].max() <= 1.0
    meta = {k: e[k] for k in ("episode_id", "expert", "goal_category", "success", "spl",
                              "steps", "code_version")}
    p = tmp_path / "x" / "e.npz"
    write_demo(p, image=e["image"], state=e["state"], action=e["action"],
               obs_spec="{}", **meta)
    back = read_demo(p)
    np.testing.assert_array_equal(back["image"], e["image"])  # quantized twice = once
    np.testing.assert_array_equal(back["state"], e["state"])
    np.testing.assert_array_equal(back["action"], e["action"])
    bad = tmp_path / "y" / "bad.npz"
    bad.parent.mkdir()
    bad.write_bytes(b"not a zip")
    with pytest.raises(DataFileError, match="bad.npz"):
        load_demos(tmp_path)
    with pytest.raises(DataFileError, match="missing.npz"):
        read_demo(tmp_path / "missing.npz")
    with pytest.raises(DataFileError, match="no demonstrations"):
        load_demos(tmp_path / "nowhere")


def test_previous_action_in_the_state(first_run, tmp_path):
    """With ``obs_prev_action`` the state ends with the one-hot of the previous action, and
    demonstrations recorded without it get exactly that state from their own actions."""
    from polo.rl.demos import read_demo
    from polo.rl.obs import N_ACTIONS, with_prev_action

    runner, out, _ = first_run
    assert runner.spec.prev_action
    ep = runner.sim.episodes("train", 1)[0]
    d = read_demo(runner.path("fbe", ep.episode_id))
    tail = d["state"][:, -N_ACTIONS:]
    assert not tail[0].any()
    np.testing.assert_array_equal(tail[1:].argmax(1), d["action"][:-1])
    assert (tail[1:].sum(1) == 1).all()
    plain = demos_runner(tmp_path, experts=["fbe"], episodes=1, obs_prev_action=False)
    plain.run()
    p = read_demo(plain.path("fbe", ep.episode_id))
    np.testing.assert_array_equal(p["action"], d["action"])
    assert p["state"].shape[1] == d["state"].shape[1] - N_ACTIONS
    np.testing.assert_allclose(with_prev_action(p["state"], p["action"]), d["state"], atol=1e-6)


def test_first_observation_matches_the_env(first_run):
    """The env seeds its detector with a salt drawn from its own RNG, the demos (like
    ``runner=eval``) with ``episode_seed(id, seed)``: with the env's detector re-seeded as the
    demos seed it, the env's observation builder gives the recorded first observation; without
    it, depth and the detector-free state features still agree."""
    from polo.episode import episode_seed
    from polo.rl.demos import read_demo
    from polo.rl.env import ObjectNavEnv
    from polo.testing import env_params

    runner, out, _ = first_run
    ep = runner.sim.episodes("train", 1)[0]
    d = read_demo(runner.path("fbe", ep.episode_id))
    env = ObjectNavEnv(sim=runner.sim, detector=runner.detector, obs_spec=runner.spec,
                       seed=runner.seed, **env_params(episodes=2))
    obs, _ = env.reset(seed=0, options={"episode": ep})
    tol = 0.5 / 255 + 1e-6
    np.testing.assert_allclose(d["image"][0, 0], obs["image"][0], atol=tol)
    detector_free = [0, 1, 2, 3, 4, 5, *range(7, len(obs["state"]))]
    np.testing.assert_allclose(d["state"][0, detector_free], obs["state"][detector_free],
                               atol=1e-6)
    env.detector.reset(goal_category=ep.goal_category,
                       receptacle_category=ep.receptacle_category,
                       instance_categories=runner.sim.house.instance_categories(),
                       camera=runner.sim.camera, seed=episode_seed(ep.episode_id, runner.seed))
    full = env._observe(env.last_observation)
    np.testing.assert_allclose(d["image"][0], full["image"], atol=tol)
    np.testing.assert_allclose(d["state"][0], full["state"], atol=1e-6)


def test_config_values_come_from_train_rl_and_bad_values_are_refused(tmp_path):
    runner = config_node("runner", ["runner=demos"])
    rl = config_node("runner", ["runner=train_rl"])
    assert (runner["obs_width"], runner["obs_height"], runner["obs_max_steps"],
            runner["obs_prev_action"]) == (
        rl["obs_width"], rl["obs_height"], rl["max_steps"], rl["obs_prev_action"])
    for kw, key in (({"experts": ["nope"]}, "runner.experts"),
                    ({"episodes": 0}, "runner.episodes"),
                    ({"max_steps": 0}, "runner.max_steps"),
                    ({"shard": 2, "num_shards": 2}, "runner.shard")):
        with pytest.raises(ConfigError, match=key):
            demos_runner(tmp_path, **kw)
    oracle = make("agent", ["agent=oracle"])
    with pytest.raises(ConfigError, match="privileged"):
        demos_runner(tmp_path, agents={"oracle": oracle}, experts=["oracle"])


def test_dagger_driver_labels_the_learners_states_with_the_experts_actions(first_run, tmp_path):
    """``runner.driver``: the shipped policy drives, FBE labels. With ``driver_mix=1`` every
    executed action is the expert's, so the files equal the plain demonstrations; with 0 the
    learner's path is recorded (the state's previous action is the executed one) while the
    labels are FBE's."""
    from polo.rl.demos import read_demo
    from polo.rl.obs import N_ACTIONS
    from polo.rl.policy import DEFAULT_POLICY

    runner, out, _ = first_run
    ep = runner.sim.episodes("train", 1)[0]
    plain = read_demo(runner.path("fbe", ep.episode_id))
    mixed = demos_runner(tmp_path / "mix1", experts=["fbe"], episodes=1, driver=DEFAULT_POLICY,
                         driver_mix=1.0)
    mixed.run()
    d1 = read_demo(mixed.path("fbe", ep.episode_id))
    assert mixed.path("fbe", ep.episode_id).parent.name == "fbe_dagger"
    assert d1["expert"] == "fbe_dagger"
    np.testing.assert_array_equal(d1["action"], plain["action"])
    np.testing.assert_allclose(d1["state"], plain["state"], atol=1e-6)

    learner = demos_runner(tmp_path / "mix0", experts=["fbe"], episodes=1, driver=DEFAULT_POLICY,
                           driver_mix=0.0)
    summary = learner.run()
    d0 = read_demo(learner.path("fbe", ep.episode_id))
    executed = d0["state"][1:, -N_ACTIONS:].argmax(1)
    assert len(d0["action"]) >= 2 and set(d0["action"].tolist()) <= {int(a) for a in Action}
    assert (executed != d0["action"][:-1]).any()  # the learner went its own way
    assert "fbe_dagger" in summary["experts"]
    with pytest.raises(ConfigError, match="runner.driver_mix"):
        demos_runner(tmp_path / "bad", driver=DEFAULT_POLICY, driver_mix=1.5)
    # the driver observes its own spec: a three-channel driver labels two-channel recordings
    two = demos_runner(tmp_path / "two", experts=["fbe"], episodes=1, driver=DEFAULT_POLICY,
                       driver_mix=1.0, obs_receptacle=False)
    assert two.learner.spec.receptacle and not two.spec.receptacle
    two.run()
    d2 = read_demo(two.path("fbe", ep.episode_id))
    assert d2["image"].shape[1] == 2
    np.testing.assert_array_equal(d2["action"], plain["action"])
    np.testing.assert_array_equal(d2["image"], plain["image"][:, :2])


def test_near_goal_starts_and_step_offset(first_run, tmp_path):
    """``runner.start=near_goal`` restarts each train episode within ``near_goal_distance`` of
    geodesic from its success region (same house and goal, deterministic, files under
    ``<expert>_near``); ``step_offset_max`` shifts the recorded step fraction by a per-episode
    draw and leaves everything else (the expert's actions, depth) as without it."""
    from polo.rl.demos import read_demo

    runner, _, _ = first_run
    sim = runner.sim
    for ep in sim.episodes("train", 3):
        near = sim.near_goal_episode(ep, 1.0, 2.5)
        assert near is not None and near == sim.near_goal_episode(ep, 1.0, 2.5)
        assert near.episode_id == ep.episode_id + "_near"
        assert (near.house_seed, near.goal_category, near.goal_instance_ids) == (
            ep.house_seed, ep.goal_category, ep.goal_instance_ids)
        assert 1.0 <= near.shortest_path <= 2.5 < ep.shortest_path
        truth = sim.dataset.episode_truth(near)
        iy, ix = truth.grid.world_to_cell(near.start.x, near.start.y)
        assert truth.geodesic[iy, ix] == pytest.approx(near.shortest_path)
        assert sim.start_cells(ep.house_seed)[iy, ix]
    assert sim.near_goal_episode(ep, 50.0, 60.0) is None

    plain = demos_runner(tmp_path / "a", experts=["fbe"], episodes=1, start="near_goal",
                         near_goal_distance=[1.0, 2.5])
    plain.run()
    shifted = demos_runner(tmp_path / "b", experts=["fbe"], episodes=1, start="near_goal",
                           near_goal_distance=[1.0, 2.5], step_offset_max=400)
    shifted.run()
    eid = sim.episodes("train", 1)[0].episode_id + "_near"
    assert plain.path("fbe", eid).parent.name == "fbe_near"
    a, b = read_demo(plain.path("fbe", eid)), read_demo(shifted.path("fbe", eid))
    np.testing.assert_array_equal(a["action"], b["action"])
    np.testing.assert_array_equal(a["image"][:, 0], b["image"][:, 0])
    frac = b["state"][:, 4] - a["state"][:, 4]  # step fraction (polo.rl.obs.STATE_FEATURES)
    assert frac[0] > 0 and np.allclose(frac, frac[0], atol=1e-6)
    for kw, key in (({"start": "nearby"}, "runner.start"),
                    ({"near_goal_distance": [3.0, 1.0]}, r"runner.near_goal_distance\[1\]"),
                    ({"near_goal_distance": 2.0}, "runner.near_goal_distance"),
                    ({"step_offset_max": -1}, "runner.step_offset_max")):
        with pytest.raises(ConfigError, match=key):
            demos_runner(tmp_path / "bad", **kw)


def test_replay_re_renders_recorded_demonstrations(first_run, tmp_path):
    """``runner.replay_from`` replays each file's executed actions through its episode: the new
    files hold the same actions and, in the channels and features both observations share, the
    same observation (checked by the runner); the receptacle channel is the new one. A file
    whose actions do not reproduce its recording is refused, naming it."""
    from polo.rl.demos import demo_files, read_demo, write_demo

    runner, out, _ = first_run
    assert runner.spec.receptacle  # the default observation has the receptacle channel
    two = demos_runner(tmp_path / "two", experts=["fbe"], episodes=1, obs_receptacle=False)
    two.run()
    src = two.demo_dir
    rep = demos_runner(tmp_path / "rep", replay_from=str(src), episodes=1)
    summary = rep.run()
    assert summary["new_episodes"] == 1 and "fbe" in summary["experts"]
    (f,) = demo_files(src)
    a, b = read_demo(f), read_demo(rep.demo_dir / "fbe" / f.name)
    c = read_demo(runner.demo_dir / "fbe" / f.name)  # recorded with the channel directly
    assert a["image"].shape[1] == 2 and b["image"].shape[1] == 3
    np.testing.assert_array_equal(b["action"], a["action"])
    np.testing.assert_array_equal(b["image"], c["image"])
    np.testing.assert_allclose(b["state"], c["state"], atol=1e-6)
    assert rep.run()["new_episodes"] == 0  # resumable

    bad = tmp_path / "bad" / "fbe"
    bad.mkdir(parents=True)
    turned = a["action"].copy()
    turned[0] = int(Action.TURN_LEFT if turned[0] != Action.TURN_LEFT else Action.TURN_RIGHT)
    write_demo(bad / f.name, image=a["image"], state=a["state"], action=turned,
               **{k: a[k] for k in ("episode_id", "expert", "goal_category", "success", "spl",
                                    "steps", "code_version")},
               obs_spec=__import__("json").dumps(a["obs_spec"]))
    with pytest.raises(DataFileError, match="replay differs"):
        demos_runner(tmp_path / "rep2", replay_from=str(tmp_path / "bad"), episodes=1).run()
    with pytest.raises(ConfigError, match="runner.replay_from"):
        demos_runner(tmp_path / "rep3", replay_from=str(tmp_path / "nowhere"))
    with pytest.raises(ConfigError, match="runner.episodes"):
        demos_runner(tmp_path / "rep4", replay_from=str(out / "demos"), episodes=1).run()


def test_executed_actions_of_dagger_files_come_from_the_previous_action():
    from polo.rl.demos import executed_actions
    from polo.rl.obs import N_ACTIONS

    executed = np.array([1, 2, 2, 0])
    state = np.zeros((4, 21), np.float32)
    state[1:, -N_ACTIONS:][np.arange(3), executed[:3]] = 1.0
    demo = {"expert": "fbe_dagger", "action": np.array([2, 2, 1, 3]), "state": state,
            "obs_spec": {"prev_action": True}, "episode_id": "e"}
    np.testing.assert_array_equal(executed_actions(demo, 800), [1, 2, 2, int(Action.STOP)])
    np.testing.assert_array_equal(executed_actions(demo, 4), [1, 2, 2, 3])  # hit the limit
    plain = {**demo, "expert": "fbe_near"}
    np.testing.assert_array_equal(executed_actions(plain, 800), plain["action"])
    with pytest.raises(ConfigError, match="previous-action"):
        executed_actions({**demo, "obs_spec": {}}, 800)
