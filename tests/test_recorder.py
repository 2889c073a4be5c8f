"""``recorder=rerun``: a recorded episode read back with rerun's own reader holds what it should."""

from __future__ import annotations

import logging
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import rerun.chunk as rrc
from hydra.utils import instantiate

from polo.testing import compose_config, config_node, make, make_sim
from polo.testing.episode import (
    record_synthetic,
    synthetic_house,
    synthetic_spec,
    synthetic_steps,
    synthetic_truth,
)
from polo.types import Action, Detection, Observation, Percept
from polo.viz import paths
from polo.viz.rerun_recorder import RerunRecorder


def rerun(**kw) -> RerunRecorder:
    """The recorder of ``recorder=rerun`` with ``kw`` replaced."""
    return make("recorder", ["recorder=rerun"], **kw)


def _record(tmp_path, n_steps=35, **kw):
    rec = rerun(output_dir=str(tmp_path), strict=kw.pop("strict", True), **kw)
    return (*record_synthetic(rec, n_steps), rec)


def _read(path):
    """entity path -> list of (is_static, record batch) of the file's recording store."""
    out = defaultdict(list)
    for chunk in rrc.RrdReader(path).stream().to_chunks():
        out[chunk.entity_path.lstrip("/")].append((chunk.is_static, chunk.to_record_batch()))
    return out


def _column(batches, name):
    """(step, value) pairs of one component over all temporal chunks, sorted by step."""
    rows = []
    for static, rb in batches:
        if static or name not in rb.schema.names:
            continue
        rows += zip(rb.column("step").to_pylist(), rb.column(name).to_pylist(), strict=True)
    return sorted(rows, key=lambda r: r[0])


def test_recording_holds_the_episode(tmp_path):
    path, spec, steps, _ = _record(tmp_path)
    assert path == str(tmp_path / "recordings" / f"{spec.episode_id}.rrd")
    reader = rrc.RrdReader(path)
    (store,) = reader.recordings()
    assert (store.application_id, store.recording_id) == ("polo", spec.episode_id)
    assert reader.blueprints(), "the default blueprint travels with the recording"

    ents = _read(path)
    expected = {
        paths.HOUSE_FLOOR, paths.HOUSE_WALLS, paths.HOUSE_RECEPTACLES, paths.HOUSE_CLUTTER,
        paths.HOUSE_OBJECTS, paths.HOUSE_GOAL_INSTANCES, paths.HOUSE_SUCCESS_REGION,
        paths.HOUSE_PROMISING, paths.ROBOT_BASE, paths.ROBOT_CAMERA, paths.TRAJECTORY,
        paths.MAP_VOXELS, paths.MAP_SCORE, paths.GOAL, paths.PLAN, paths.CAMERA_DEPTH,
        paths.CAMERA_RGB, paths.DETECTIONS_GOAL, paths.DETECTIONS_RECEPTACLE, paths.EVENTS,
        paths.metric("explored_area"), paths.metric("path_length"), paths.result("success"),
        paths.SUMMARY,
    }
    assert expected <= set(ents), expected - set(ents)
    for e in (paths.HOUSE_WALLS, paths.HOUSE_RECEPTACLES, paths.HOUSE_GOAL_INSTANCES):
        assert all(static for static, _ in ents[e]), f"{e} must be static"

    # one robot pose per step on the `step` timeline, equal to the episode's poses
    poses = [s[1].obs.pose for s in steps]
    tr = _column(ents[paths.ROBOT_BASE], "Transform3D:translation")
    assert [t for t, _ in tr] == list(range(len(steps)))
    np.testing.assert_allclose([v[0] for _, v in tr], [[p.x, p.y, 0.0] for p in poses], atol=1e-5)
    quats = np.array([v[0] for _, v in _column(ents[paths.ROBOT_BASE], "Transform3D:quaternion")])
    yaw = 2 * np.arctan2(quats[:, 2], quats[:, 3])
    np.testing.assert_allclose(np.cos(yaw), [np.cos(p.yaw) for p in poses], atol=1e-5)
    np.testing.assert_allclose(np.sin(yaw), [np.sin(p.yaw) for p in poses], atol=1e-5)
    depth = _column(ents[paths.CAMERA_DEPTH], "DepthImage:buffer")
    assert [t for t, _ in depth] == list(range(len(steps)))

    # the last trajectory strip is the path of the episode (positions, turns collapsed)
    xy = [(p.x, p.y) for p in poses]
    visited = [q for i, q in enumerate(xy) if i == 0 or q != xy[i - 1]]
    strips = _column(ents[paths.TRAJECTORY], "LineStrips3D:strips")
    last_strip = np.asarray(strips[-1][1][0])
    np.testing.assert_allclose(last_strip[:, :2], visited, atol=1e-5)

    # voxels every 10 steps, metrics every step with the values passed in
    assert [t for t, _ in _column(ents[paths.MAP_VOXELS], "Points3D:positions")] == [0, 10, 20, 30]
    pl = _column(ents[paths.metric("path_length")], "Scalars:scalars")
    np.testing.assert_allclose([v[0] for _, v in pl], [s[4]["path_length"] for s in steps])
    assert _column(ents[paths.result("success")], "Scalars:scalars")[0][1] == [1.0]


def test_logging_failure_warns_and_counts_but_does_not_stop(tmp_path, caplog):
    class BrokenMaps:
        def occupied_voxels(self, max_points=None):
            raise RuntimeError("mapper bug")

    house = synthetic_house()
    rec = rerun(output_dir=str(tmp_path), voxels_every=1)
    rec.start_episode(synthetic_spec(house), house, synthetic_truth(house))
    depth = np.ones((16, 12), np.float32)
    for step, (_, percept, *_rest) in enumerate(synthetic_steps(house, 3, height=16, width=12)):
        percept = Percept(obs=Observation(depth=depth, instance_ids=depth.astype(np.int32),
                                          pose=percept.obs.pose),
                          detection=Detection(depth * 0, depth * 0), maps=BrokenMaps())
        with caplog.at_level(logging.WARNING, logger="polo.viz.rerun_recorder"):
            rec.log_step(step, percept, Action.MOVE_FORWARD, None, {"x": 1.0})
    assert rec.errors == {"voxels": 3}
    warnings = [r for r in caplog.records if "failed to log voxels" in r.getMessage()]
    assert len(warnings) == 1 and warnings[0].exc_info is not None  # once, with the traceback
    with caplog.at_level(logging.ERROR, logger="polo.viz.rerun_recorder"):
        path = rec.end_episode({"episode_id": "x"})
    assert Path(path).is_file() and "logging failures" in caplog.text
    assert paths.metric("x") in _read(path)

    strict = rerun(output_dir=str(tmp_path / "strict"), voxels_every=1, strict=True)
    strict.start_episode(synthetic_spec(house), house, synthetic_truth(house))
    with pytest.raises(RuntimeError, match="mapper bug"):
        strict.log_step(0, percept, Action.MOVE_FORWARD, None, {})
    strict.close()


def test_episode_cap_and_bad_values(tmp_path):
    house = synthetic_house()
    rec = rerun(output_dir=str(tmp_path), episodes=1)
    for i in range(2):
        rec.start_episode(synthetic_spec(house, f"ep{i}"), house, synthetic_truth(house))
        out = rec.end_episode({})
        assert (out is not None) == (i == 0)
    assert sorted(p.name for p in (tmp_path / "recordings").iterdir()) == ["ep0.rrd"]
    from polo.errors import ConfigError

    with pytest.raises(ConfigError, match="recorder.voxels_every"):
        rerun(output_dir=str(tmp_path), voxels_every=-1)


def _compose(overrides, tmp_path):
    return compose_config(overrides, tmp_path)


def test_recorder_none_and_rerun_from_config(tmp_path):
    assert instantiate(_compose(["recorder=none"], tmp_path).recorder) is None
    rec = instantiate(_compose(["recorder=rerun", "recorder.voxels_every=5"], tmp_path).recorder)
    assert isinstance(rec, RerunRecorder)
    assert rec.output_dir == tmp_path and rec.voxels_every == 5
    assert not (tmp_path / "recordings").exists(), "constructing writes nothing"


def test_real_sim_episode_is_recorded(tmp_path):
    """End to end with the real simulator, mapper and episode loop (skips until they exist)."""
    pytest.importorskip("polo.sim.mujoco_sim")
    pytest.importorskip("polo.metrics.coverage")
    pytest.importorskip("polo.mapping.voxel_map")
    from polo.episode import run_episode

    class NoDetector:  # zero scores: the recorder only needs the shapes
        def reset(self, **kw):
            pass

        def __call__(self, obs):
            z = np.zeros(obs.depth.shape, np.float32)
            return Detection(z, z)

    sim = make_sim(backend="raycast", render_rgb=False)
    episode = sim.episodes("val", 1)[0]
    rec = rerun(output_dir=str(tmp_path), voxels_every=5, strict=True)
    agent = make("agent", ["agent=random"], stop_probability=0.0)
    agent.uses_maps = True  # a random agent that still updates the map (voxels to record)
    res = run_episode(sim=sim, detector=NoDetector(), mapper=make("mapper"), agent=agent,
                      episode=episode, recorder=rec, max_steps=12,
                      checked_distance=config_node("runner")["checked_distance"])
    ents = _read(res["recording"])
    tr = _column(ents[paths.ROBOT_BASE], "Transform3D:translation")
    assert [t for t, _ in tr] == list(range(res["steps"]))
    assert paths.MAP_VOXELS in ents and paths.HOUSE_WALLS in ents


def test_a_recorder_added_to_a_finished_run_records_its_episodes(tmp_path, capsys):
    """``recorder=rerun`` on a run dir whose episodes are done: they are re-run to be recorded,
    their records stay byte for byte, and the closing line names the recordings."""
    from polo.testing import eval_runner

    fast = ["agent=fbe", "runner.episodes=2", "runner.max_steps=15", "runner.progress=false",
            "runner.split=val"]
    eval_runner(tmp_path, fast).run()
    before = (tmp_path / "episodes.jsonl").read_bytes()
    capsys.readouterr()
    eval_runner(tmp_path, [*fast, "recorder=rerun"]).run()
    assert (tmp_path / "episodes.jsonl").read_bytes() == before  # nothing duplicated
    assert sorted(p.name for p in (tmp_path / "recordings").glob("*.rrd")) == [
        "val_h20000_e000.rrd", "val_h20000_e001.rrd"]
    assert capsys.readouterr().out.strip().endswith("2 recordings in "
                                                     f"{tmp_path / 'recordings'}")


def test_recorder_png_draws_each_episode(tmp_path, capsys):
    from polo.testing import eval_runner

    fast = ["agent=polo_r", "runner.episodes=1", "runner.max_steps=40", "runner.progress=false",
            "runner.split=val", "recorder=png"]
    summary = eval_runner(tmp_path, fast).run()
    pic = tmp_path / "pictures" / "val_h20000_e000.png"
    assert summary["episodes"] == 1 and pic.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pic.stat().st_size > 50_000  # the house, the path and the goals, not an empty frame
    assert capsys.readouterr().out.strip().endswith(f"1 recording in {tmp_path / 'pictures'}")
    with pytest.raises(Exception, match="recorder.episodes"):
        make("recorder", ["recorder=png"], output_dir=str(tmp_path), episodes=0)
