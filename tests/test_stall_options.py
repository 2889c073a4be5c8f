"""The search-protocol options measured against stalls (all off under protocol v1):
agent.block_stalled_passage, agent.look_around, mapper.checked_for_good / checked_rule,
scorer.elevation_deg."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from polo.errors import ConfigError  # noqa: E402
from polo.testing import camera, compose_config, make  # noqa: E402
from polo.testing.grids import synthetic_house_grid  # noqa: E402
from polo.testing.scenes import BoxScene  # noqa: E402
from polo.types import Action, Detection, Pose  # noqa: E402

CAM = camera()


# -- mapper.checked_for_good ----------------------------------------------------------------------
def _table_top(m) -> tuple[np.ndarray, np.ndarray]:
    """(object-probability log-odds, occupied mask) of the table top layer."""
    g = m.grid3d
    iz = int(0.72 / g.voxel_size)
    ix0, ix1 = (int(math.floor((x - g.origin_x) / g.voxel_size)) for x in (1.05, 1.95))
    iy0, iy1 = (int(math.floor((y - g.origin_y) / g.voxel_size)) for y in (-0.45, 0.45))
    return (m.log_odds_prob[iz, iy0:iy1, ix0:ix1].copy(),
            m.log_odds_occ[iz, iy0:iy1, ix0:ix1] > 0)


def _rule_mapper(rule: str, start: Pose):
    """A mapper with checked_for_good 2.5 m and ``rule``, reset at ``start``."""
    m = make("mapper", extent_x=8.0, extent_y=8.0, checked_for_good=2.5, checked_rule=rule)
    m.reset(start, CAM, None)
    return m


def _look(m, scene, pose, frames, goal=False):
    obs = scene.render(pose, CAM)
    recp = (obs.instance_ids == 10).astype(np.float32)
    for _ in range(frames):
        m.update(obs, Detection(recp if goal else np.zeros_like(recp), recp))


@pytest.mark.parametrize("for_good", [None, 2.5])
def test_a_checked_table_top_stays_checked_only_with_checked_for_good(for_good):
    scene = BoxScene().add((1.0, -0.5, 0.0), (2.0, 0.5, 0.75), 10)
    near, far = Pose(0.3, 0.0, 0.0), Pose(-1.0, 0.0, 0.0)
    m = make("mapper", extent_x=8.0, extent_y=8.0, checked_for_good=for_good)
    m.reset(near, CAM, None)
    _look(m, scene, near, 2)  # checked from close: below the prior
    top, occ = _table_top(m)
    checked = occ & (top < m.l0)
    assert checked.sum() > 50
    _look(m, scene, far, 3)  # seen again from 2-3 m, no goal
    after, _ = _table_top(m)
    if for_good is None:  # today's model: far frames raise it above the prior again
        assert (after[checked] > m.l0).mean() > 0.4
    else:
        assert (after[checked] < m.l0).all()
        _look(m, scene, near, 2, goal=True)  # a goal detection still counts
        assert (_table_top(m)[0][checked] > m.l0).mean() > 0.5
    with pytest.raises(ConfigError, match="checked_for_good"):
        make("mapper", checked_for_good=0)


def test_no_far_raise_refuses_only_the_far_raise_and_keeps_the_evidence_of_detections():
    """checked_rule=no_far_raise: a table top checked from close stays below the prior when seen
    again from far; but close misses and goal detections keep counting as unchecked, so a
    detector that misses every other close frame still leaves the goal above the prior, where
    the "floor" rule drops it back to p_min on each miss."""
    scene = BoxScene().add((1.0, -0.5, 0.0), (2.0, 0.5, 0.75), 10)
    near, far = Pose(0.3, 0.0, 0.0), Pose(-1.0, 0.0, 0.0)
    ends = {}
    for rule in ("floor", "no_far_raise"):
        m = _rule_mapper(rule, near)
        _look(m, scene, near, 2)
        top, occ = _table_top(m)
        checked = occ & (top < m.l0)
        assert checked.sum() > 50
        _look(m, scene, far, 3)
        assert (_table_top(m)[0][checked] < m.l0).all(), rule
        for _ in range(3):  # a noisy detector: a detection, then a miss, three times
            _look(m, scene, near, 1, goal=True)
            _look(m, scene, near, 1)
        ends[rule] = (_table_top(m)[0][checked] > m.l0).mean()
    assert ends["floor"] == 0.0
    assert ends["no_far_raise"] > 0.5
    # a surface first seen from far (no close look lowered it) is not checked: far views raise it
    m = _rule_mapper("no_far_raise", far)
    _look(m, scene, far, 3)
    top, occ = _table_top(m)
    assert (top[occ] > m.l0).mean() > 0.4
    with pytest.raises(ConfigError, match="checked_rule"):
        make("mapper", checked_for_good=2.5, checked_rule="forever")


def test_seen_close_checks_a_surface_seen_only_from_mid_range():
    """checked_rule=seen_close: a table top seen from 1.5-2.3 m (inside checked_for_good, beyond
    the likelihood's close look, so every frame raises it) never gets checked under no_far_raise
    and becomes promising, the loop of a robot that keeps viewing a shelf from where it stands;
    under seen_close the first such frame checks it: at most the prior, and further frames do not
    raise it. A goal detection un-checks it for good: from then on misses and detections follow
    the likelihood (so a noisy detector's misses on the goal do not drop it to the prior)."""
    scene = BoxScene().add((1.0, -0.5, 0.0), (2.0, 0.5, 0.75), 10)
    mid, near = Pose(-0.3, 0.0, 0.0), Pose(0.3, 0.0, 0.0)
    tops = {}
    for rule in ("no_far_raise", "seen_close"):
        m = _rule_mapper(rule, mid)
        _look(m, scene, mid, 4)
        top, occ = _table_top(m)
        assert occ.sum() > 50
        tops[rule] = top[occ]
    assert (tops["no_far_raise"] > math.log(0.05 / 0.95)).mean() > 0.5  # promising (scorer delta)
    assert (tops["seen_close"] <= m.l0 + 1e-6).all()
    # a goal detection un-checks; a miss from close then lowers it by the likelihood only
    _look(m, scene, near, 1, goal=True)
    top, occ = _table_top(m)
    raised = occ & (top > m.l0)
    assert raised.sum() > 50
    _look(m, scene, mid, 2)  # far views again: the voxels with goal evidence are not capped
    assert (_table_top(m)[0][raised] > m.l0).mean() > 0.5


def test_far_checks_check_a_surface_after_that_many_raising_looks_and_a_detection_protects_it():
    """mapper.far_checks (no_far_raise): a table top seen only from 1.5-2.3 m is raised by every
    look and never checked (the trap of a shelf level that the level above hides from close);
    with far_checks=3 the first two looks raise it as before, the third checks it (at most the
    prior) and later looks no longer raise it. A voxel that had a goal detection is never
    far-checked. far_checks needs checked_for_good and no_far_raise."""
    scene = BoxScene().add((1.0, -0.5, 0.0), (2.0, 0.5, 0.75), 10)
    mid = Pose(-0.3, 0.0, 0.0)
    delta = math.log(0.05 / 0.95)  # the scorer's promising threshold
    m = make("mapper", extent_x=8.0, extent_y=8.0, checked_for_good=2.5,
             checked_rule="no_far_raise", far_checks=3)
    m.reset(mid, CAM, None)
    _look(m, scene, mid, 2)
    top, occ = _table_top(m)
    assert occ.sum() > 50 and (top[occ] > delta).mean() > 0.5  # two raising looks: promising
    _look(m, scene, mid, 1)
    top, occ = _table_top(m)
    assert (top[occ] > delta).mean() < 0.05  # the third: checked
    _look(m, scene, mid, 3)
    after, occ2 = _table_top(m)
    assert (after[occ2 & occ] <= m.l0 + 1e-6).all()  # stays checked
    # the same looks with a goal detection first: those voxels follow the likelihood
    m = make("mapper", extent_x=8.0, extent_y=8.0, checked_for_good=2.5,
             checked_rule="no_far_raise", far_checks=3)
    m.reset(mid, CAM, None)
    _look(m, scene, mid, 1, goal=True)
    _look(m, scene, mid, 5)
    top, occ = _table_top(m)
    assert (top[occ] > delta).mean() > 0.5
    for bad in ({"far_checks": 0}, {"far_checks": 3, "checked_for_good": None},
                {"far_checks": 3, "checked_for_good": 2.5, "checked_rule": "floor"}):
        with pytest.raises(ConfigError, match="far_checks"):
            make("mapper", **bad)


# -- scorer.elevation_deg -----------------------------------------------------------------------
def test_camera_elevations_count_fewer_voxels_and_bad_ranges_are_refused():
    from polo.scoring.rayset import make_rayset

    grid, nav = synthetic_house_grid(seed=1, size=96)
    cand = np.argwhere(nav)[::97][:12]
    full = make("scorer", ["+scorer=polo"], elevation_deg=None)
    cam = make("scorer", ["+scorer=polo"], elevation_deg=[-57.1, -2.9])
    kw = dict(n_azimuth=full.n_azimuth, n_elevation=64, range_m=full.range_m,
              camera_height=full.camera_height, resolution=grid.grid.resolution,
              n_layers=grid.state.shape[0])
    slopes = make_rayset(**kw, elevation_deg=(-57.1, -2.9)).slopes
    assert len(slopes) == 64 and (slopes >= math.tan(math.radians(-57.11))).all()
    assert (slopes <= math.tan(math.radians(-2.89))).all()
    e_full, _ = full.sums(grid, cand)
    e_cam, _ = cam.sums(grid, cand)
    assert (e_cam <= e_full + 1e-6).all() and (e_cam < e_full).any()
    for bad in ([-10, -20], [0], "x", [-100, 0]):
        with pytest.raises(ConfigError, match="elevation_deg"):
            make("scorer", ["+scorer=polo"], elevation_deg=bad)


# -- agent.look_around ----------------------------------------------------------------------------
def _episode(agent, overrides, steps):
    from hydra.utils import instantiate

    from polo.episode import run_episode

    cfg = compose_config([f"agent={agent}", "detector=gt", "protocol=v1", *overrides])
    sim = instantiate(cfg.sim)
    ag = instantiate(cfg.agent)
    modes = []

    class Modes:
        def start(self, *a):
            pass

        def step(self, step, percept, action, info):
            modes.append((getattr(info, "mode", None), action))

        def end(self, result):
            return {}

    r = run_episode(sim=sim, detector=instantiate(cfg.detector), mapper=instantiate(cfg.mapper),
                    agent=ag, episode=sim.episodes("val", 1)[0], max_steps=steps,
                    checked_distance=cfg.runner.checked_distance, hooks=(Modes(),))
    return r, modes, ag


def test_look_around_turns_a_full_circle_at_the_start_and_on_reached_goals():
    _, modes, _ = _episode("fbe", ["agent.look_around=start"], 14)
    assert modes[:12] == [("look_around", Action.TURN_LEFT)] * 12
    assert modes[12][0] != "look_around"
    _, none, _ = _episode("fbe", [], 14)
    assert all(m != "look_around" for m, _ in none)
    _, goals, _ = _episode("fbe", ["agent.look_around=goals"], 120)
    runs = [len(list(g)) for k, g in __import__("itertools").groupby(m for m, _ in goals)
            if k == "look_around"]
    assert runs[0] == 12 and len(runs) >= 2 and all(r >= 11 for r in runs[1:])
    with pytest.raises(ConfigError, match="look_around"):
        make("agent", ["agent=fbe"], look_around="always")


# -- agent.block_stalled_passage ------------------------------------------------------------------
def test_the_watchdog_blocks_the_passage_beyond_the_closest_point_reached():
    from polo.planning.planner import descend_path

    ag = make("agent", ["agent=polo_r"], block_stalled_passage=True)
    ag.reset(None, CAM)
    # a straight corridor field: the goal at x = 3 m, the robot stuck at x = 1 m
    from polo.types import GridSpec2D

    g = GridSpec2D(origin_x=0.0, origin_y=0.0, resolution=0.1, ny=10, nx=40)
    xx = (np.arange(40) + 0.5) * 0.1
    field = np.tile(np.abs(3.05 - xx), (10, 1))
    pmap = type("P", (), {"grid": g})()
    path = descend_path(field, g, 1.0, 0.5)
    assert len(path) > 5
    ag._block_passage((1.0, 0.5), pmap, field)
    assert ag._blocked_passages == 1 and len(ag._bumps) == 1
    bx, by = ag._bumps[0]
    assert ag.forward_step - 1e-9 <= bx - 1.0 <= ag.forward_step + 0.15 and abs(by - 0.5) < 0.3


# -- the ablation's arms and table --------------------------------------------------------------
@pytest.mark.parametrize("arm", ["baseline", "passage", "look", "checked", "elevation", "wide",
                                 "replan", "combined", "nav", "hold", "nav_hold",
                                 "nav_hold_elev"])
def test_every_ablation_arm_instantiates_and_labels_its_records(arm, tmp_path):
    from hydra.utils import instantiate

    agent = "polo_r" if arm in ("elevation", "nav_hold_elev") else "polonet"
    cfg = compose_config(["experiment=stall_ablation", f"+arm={arm}", f"agent={agent}"], tmp_path)
    assert cfg.runner.labels.arm == arm and cfg.runner.split == "val"
    ag = instantiate(cfg.agent)
    mp = instantiate(cfg.mapper)
    nav = ("passage", "combined", "nav", "nav_hold", "nav_hold_elev")
    assert ag.block_stalled_passage == (arm in nav)
    assert ag.look_around == ("goals" if arm in ("look", *nav[1:]) else "none")
    held = ("hold", "nav_hold", "nav_hold_elev")
    assert mp.checked_for_good == (2.5 if arm in ("checked", "combined", *held) else None)
    assert mp.checked_rule == ("no_far_raise" if arm in held else "floor")
    if arm in ("elevation", "nav_hold_elev"):
        assert ag.scorer.elevation_deg == (-57.1, -2.9)
    assert ag.grid_size == (384 if arm == "wide" else 192)
    assert ag.replan_every == (150 if arm == "replan" else 30)


def test_the_ablation_table_pairs_each_arm_with_the_baseline():
    from polo.metrics.ablation import ablation_markdown, ablation_rows

    def rec(eid, arm, success, curve):
        return {"episode_id": eid, "agent": "polonet", "detector": "gt", "arm": arm,
                "success": success, "called_stop": bool(success), "spl": 0.5 * success,
                "explored_area": curve[-1], "path_length": 10.0, "explored_curve": curve}

    stall, ok = [1.0] * 400, list(np.linspace(0, 50, 100))
    recs = [rec(f"e{i}", "baseline", 0.0, stall) for i in range(6)]
    recs += [rec(f"e{i}", "passage", 1.0, ok) for i in range(6)]
    recs += [rec("e9", "passage", 1.0, ok)]  # not run by the baseline: not counted
    rows = ablation_rows(recs)
    base, arm = rows
    assert base["arm"] == "baseline" and base["stalled"] == 6 and base["timeout"] == 6
    assert arm["n"] == 6 and arm["success"] == 1.0 and arm["stalled"] == 0
    assert arm["vs_success"].diff == 1.0 and arm["vs_success"].a_only == 6
    assert arm["vs_success"].p_mcnemar == pytest.approx(2 * 0.5 ** 6)
    assert arm["vs_stalled"].diff == -1.0
    md = ablation_markdown(rows)
    assert "| polonet | gt | passage | 6 | 100.0 | +100.0" in md


def test_the_ablation_tool_pairs_against_a_named_baseline_arm(tmp_path, capsys):
    from polo.results import write_records
    from polo.tools.stall_ablation import main

    def rec(eid, arm, success):
        return {"episode_id": eid, "agent": "polo_2d", "detector": "gt", "arm": arm,
                "success": success, "called_stop": bool(success), "spl": 0.5 * success,
                "explored_area": 50.0, "path_length": 10.0, "floor_area": 60.0,
                "explored_curve": list(np.linspace(0, 50, 100))}

    write_records(tmp_path / "episodes_a.jsonl.gz",
                  [rec(f"e{i}", "floor2d", 0.0) for i in range(4)]
                  + [rec(f"e{i}", "support2d", 1.0) for i in range(4)])
    assert main([str(tmp_path), "--baseline", "floor2d"]) == 0
    md = (tmp_path / "ablation.md").read_text()
    assert "against the `floor2d` arm" in md
    assert "| polo_2d | gt | support2d | 4 | 100.0 | +100.0" in md
    capsys.readouterr()
    # one baseline per agent: a group pairs against the first listed arm it ran
    write_records(tmp_path / "episodes_b.jsonl.gz",
                  [{**rec(f"e{i}", "v9", 1.0), "agent": "polo_r"} for i in range(4)]
                  + [{**rec(f"e{i}", "lambda001", float(i < 2)), "agent": "polo_r"}
                     for i in range(4)])
    assert main([str(tmp_path), "--baseline", "floor2d,v9"]) == 0
    md = (tmp_path / "ablation.md").read_text()
    assert "against the `floor2d` / `v9` arm" in md
    assert "| polo_2d | gt | support2d | 4 | 100.0 | +100.0" in md
    assert "| polo_r | gt | lambda001 | 4 | 50.0 | -50.0" in md
    (tmp_path / "episodes_b.jsonl.gz").unlink()
    capsys.readouterr()
    assert main([str(tmp_path)]) == 2  # no arm named baseline: one line naming the arms
    err = capsys.readouterr().err.strip()
    assert "'baseline'" in err and "floor2d, support2d" in err and "\n" not in err


def test_the_lambda2d_arm_sets_only_the_decay():
    from omegaconf import OmegaConf

    base = compose_config(["experiment=stall_ablation", "protocol=v11", "agent=polo_2d"])
    arm = compose_config(["experiment=stall_ablation", "protocol=v11", "+arm=lambda2d",
                          "agent=polo_2d"])
    assert arm.agent.lambda_ == 0.01 and base.agent.lambda_ == 0.1
    a, b = (OmegaConf.to_container(c.agent, resolve=True) for c in (base, arm))
    assert {k for k in a if a[k] != b[k]} == {"lambda_"}
    assert arm.runner.labels.arm == "lambda2d"


def test_the_support2d_arm_sets_only_polo_2d_column_probability():
    from hydra.utils import instantiate

    cfg = compose_config(["experiment=stall_ablation", "protocol=v10", "+arm=support2d",
                          "agent=polo_2d"])
    assert cfg.runner.labels.arm == "support2d"
    assert instantiate(cfg.agent.scorer).column_prob == "support"
    assert compose_config(["agent=polo_2d", "protocol=v10"]).agent.scorer.column_prob == "max"


def test_rejudged_records_follow_the_new_success_rule():
    from polo.metrics.ablation import rejudged

    base = {"agent": "polo_r", "detector": "gt", "arm": "v8", "split": "val", "path_length": 8.0,
            "shortest_path": 4.0, "goal_detected_frames": 5, "goal_view_frames": 9,
            "goal_close_detected": 2, "goal_close_views": 3, "steps": 100, "stop_reason": "found"}
    recs = [{**base, "episode_id": "a", "called_stop": True, "success": 0.0, "spl": 0.0},
            {**base, "episode_id": "b", "called_stop": True, "success": 1.0, "spl": 0.5},
            {**base, "episode_id": "c", "called_stop": False, "success": 0.0, "spl": 0.0,
             "stop_reason": None, "steps": 1250}]
    out = {r["episode_id"]: r for r in rejudged(recs, lambda r: r["episode_id"] != "b", "v7",
                                                "navigable")}
    a, b = out["a"], out["b"]
    assert a["success"] == 1.0 and a["spl"] == 0.5 and a["outcome"] == "success"
    assert a["failure_kind"] is None
    assert b["success"] == 0.0 and b["spl"] == 0.0 and b["outcome"] == "wrong_stop"
    assert out["c"]["success"] == 0.0  # never stopped: the rule is not asked
    assert {r["arm"] for r in out.values()} == {"v7"}
    assert out["a"]["judged"] == {"from_arm": "v8", "success_cells": "navigable"}
    assert recs[0]["success"] == 0.0  # the input is left as it was


def test_stalls_split_into_trapped_and_exhausted_with_floor_areas_filled_in():
    from polo.metrics.ablation import ablation_markdown, ablation_rows, with_floor_areas

    grow = list(np.linspace(0.0, 40.0, 100))
    trapped, exhausted = grow + [40.0] * 400, [2 * v for v in grow] + [80.0] * 400
    recs = [{"episode_id": f"e{i}", "agent": "polo_r", "detector": "gt", "arm": "baseline",
             "house_seed": 7 + (i % 2), "success": 0.0, "called_stop": False, "spl": 0.0,
             "explored_area": c[-1], "path_length": 30.0, "explored_curve": c}
            for i, c in enumerate((trapped, exhausted, trapped))]
    recs[2]["floor_area"] = 45.0  # recorded: kept (40 of 45 m²: exhausted)
    filled = with_floor_areas(recs, {7: 100.0, 8: 90.0}.__getitem__)
    assert [r["floor_area"] for r in filled] == [100.0, 90.0, 45.0]
    assert "floor_area" not in recs[0]  # the input is not changed
    row = ablation_rows(filled)[0]
    assert (row["stalled"], row["trapped"], row["exhausted"]) == (3, 1, 2)
    assert "| 3 (1 / 2) |" in ablation_markdown([row])
    assert ablation_rows(recs)[0]["trapped"] == 0  # without floor areas: no kinds


def test_published_ablation_records_round_trip(tmp_path):
    from polo.metrics.ablation import ablation_rows, publish
    from polo.results import read_records

    recs = [{"episode_id": f"e{i}", "agent": "fbe", "detector": "gt", "arm": arm,
             "success": 1.0, "spl": 0.5, "explored_area": 5.0, "path_length": 2.0,
             "explored_curve": [0.0, 5.0]} for i in range(3) for arm in ("baseline", "look")]
    out = publish(recs, tmp_path)
    assert sorted(n for _, n in out) == [3, 3]
    back = [r for f in sorted(tmp_path.glob("episodes_*.jsonl.gz")) for r in read_records(f)]
    assert ablation_rows(back) == ablation_rows(recs)
    first = (tmp_path / "episodes_fbe_gt_look.jsonl.gz").read_bytes()
    publish(recs, tmp_path)  # the same records again: the same bytes
    assert (tmp_path / "episodes_fbe_gt_look.jsonl.gz").read_bytes() == first


# -- agent.approach_guard -------------------------------------------------------------------------
class _OpenRoom:
    """Maps of an explored, obstacle-free 6 x 6 m room with goal voxels of settable p."""

    def __init__(self):
        from polo.types import GridSpec2D

        self.grid = GridSpec2D(-3.0, -3.0, 0.05, 120, 120)
        self.goals = {}  # (x, y) -> p

    def navigable_2d(self):
        return np.ones((120, 120), bool), self.grid

    def explored_2d(self):
        return np.ones((120, 120), bool), self.grid

    def frontiers_2d(self):
        return np.zeros((120, 120), bool), self.grid

    def max_goal_probability(self):
        (x, y), p = max(self.goals.items(), key=lambda kv: kv[1])
        return p, np.array([x, y, 0.75])

    def goal_probability_at(self, xyz):
        return self.goals.get((round(float(xyz[0]), 3), round(float(xyz[1]), 3)), 0.0)


def _act(ag, maps, pose):
    from polo.types import Observation, Percept

    obs = Observation(depth=np.zeros((2, 2), np.float32), instance_ids=np.zeros((2, 2), np.int32),
                      pose=pose)
    ag.act(Percept(obs=obs, detection=None, maps=maps))
    return ag.last_info


@pytest.mark.parametrize("guard", [False, True])
def test_approach_guard_keeps_its_target_while_it_stays_found(guard):
    ag = make("agent", ["agent=polo_r"], approach_guard=guard)
    ag.reset(None, CAM)
    maps, pose = _OpenRoom(), Pose(0.0, 0.0, 0.0)
    maps.goals = {(2.0, 0.0): 0.99}
    assert _act(ag, maps, pose).goal_xy == (2.0, 0.0)
    maps.goals[(-2.0, 0.0)] = 0.999  # a second, more probable voxel appears
    info = _act(ag, maps, pose)
    assert info.mode == "approach"
    assert info.goal_xy == ((2.0, 0.0) if guard else (-2.0, 0.0))
    maps.goals[(2.0, 0.0)] = 0.3  # the kept target is no longer found: the most probable again
    assert _act(ag, maps, pose).goal_xy == (-2.0, 0.0)


def test_approach_guard_blocks_passages_then_rejects_a_target_it_cannot_get_closer_to():
    from polo.agents.map_agent import APPROACH_BLOCKS

    ag = make("agent", ["agent=fbe"], approach_guard=True)
    ag.reset(None, CAM)
    maps, pose = _OpenRoom(), Pose(0.0, 0.0, 0.0)
    maps.goals = {(2.0, 0.0): 0.99}
    modes = []
    while not ag._rejected and len(modes) < 200:  # the robot never moves
        modes.append(_act(ag, maps, pose).mode)
    assert ag._blocked_passages == APPROACH_BLOCKS and len(ag._rejected) == 1
    assert set(modes[:-1]) == {"approach"} and modes[-1] != "approach"  # explores instead
    assert len(modes) > (APPROACH_BLOCKS + 1) * ag.progress_steps


@pytest.mark.parametrize("stop_at_rejected", [False, True])
def test_a_rejected_found_goal_stops_the_robot_that_comes_close_only_with_stop_at_rejected(
        stop_at_rejected):
    """The approach-and-stop logic is the map agents' (FBE here: exploring needs no scorer)."""
    ag = make("agent", ["agent=fbe"], approach_guard=True, stop_at_rejected=stop_at_rejected)
    ag.reset(None, CAM)
    maps, pose = _OpenRoom(), Pose(0.0, 0.0, 0.0)
    maps.goals = {(2.0, 0.0): 0.99}
    for _ in range(200):  # the robot never moves: the approach is given up
        _act(ag, maps, pose)
        if ag._rejected:
            break
    assert len(ag._rejected) == 1
    assert _act(ag, maps, Pose(1.0, 0.0, 0.0)).mode != "stop"  # 1 m away: beyond stop_distance
    info = _act(ag, maps, Pose(1.4, 0.0, 0.0))  # within stop_distance (0.8 m) of the found goal
    assert (info.mode == "stop") is stop_at_rejected
    assert compose_config(["agent=polo_r", "protocol=v7"]).agent.stop_at_rejected
    assert not compose_config(["agent=polonet", "protocol=v6"]).agent.stop_at_rejected


@pytest.mark.parametrize("arm_name,protocol,agent", [
    ("v2", "v2", "polo_r"), ("nav_hold_guard", "v2", "polonet"),
    ("v3", "v3", "polo_r"), ("nav_hold_guard_fine", "v3", "polonet"), ("fbe_v3", "v3", "fbe"),
    ("v4", "v4", "polo_r"), ("net_v4", "v4", "polonet"), ("fbe_v4", "v4", "fbe"),
    ("v5", "v5", "polo_r"), ("net_v5", "v5", "polonet"), ("fbe_v3", "v5", "fbe"),
    ("v6", "v6", "polo_r"), ("net_v6", "v6", "polonet"), ("fbe_v6", "v6", "fbe"),
    ("v7", "v7", "polo_r"), ("net_v7", "v7", "polonet"), ("fbe_v7", "v7", "fbe"),
    ("v8", "v8", "polo_r"), ("net_v8", "v8", "polonet"), ("fbe_v8", "v8", "fbe"),
    ("v9", "v9", "polo_r"), ("fbe_v9", "v9", "fbe"),
    ("net6_v6", "v6", "polonet"), ("net6_v8", "v8", "polonet"), ("net6_v9", "v9", "polonet")])
def test_the_protocol_arms_are_their_protocols(arm_name, protocol, agent):
    """arm v2 / v3 = protocol=v2 / v3 for POLo-R; nav_hold_guard / nav_hold_guard_fine the same
    for POLoNet (its full ray set), fbe_v3 / fbe_v4 = v3 (and v5) / v4 for FBE (which never looks
    around; v5's spent goals are the scorer agents'). POLoNet's arms keep the network labelled
    under v1 (polonet.pt), also net_v6, where protocol v6 names the one relabelled under v6;
    net6_v6 / net6_v8 are those protocols with it."""
    from omegaconf import OmegaConf

    arm = compose_config(["experiment=stall_ablation", f"+arm={arm_name}", f"agent={agent}"])
    keep = (["agent.scorer.checkpoint=null"]
            if agent == "polonet" and not arm_name.startswith("net6") else [])
    proto = compose_config(["experiment=stall_ablation", f"protocol={protocol}", f"agent={agent}",
                            *keep])
    for node in ("agent", "mapper", "sim"):
        assert OmegaConf.to_container(arm[node], resolve=True) == \
            OmegaConf.to_container(proto[node], resolve=True), node


AGENTS = ("random", "oracle", "fbe", "max_coverage", "max_prob", "polo_2d", "polo_r", "polo_exact",
          "polonet", "rl")


@pytest.mark.parametrize("old, new, keys", [
    ("v9", "v10", {"floor_is_obstacle": (True, False)}),
    ("v10", "v11", {"column_prob": ("max", "support")}),
])
def test_protocols_v10_and_v11_change_only_polo_2d(old, new, keys):
    from omegaconf import OmegaConf

    for agent in AGENTS:
        a_cfg = compose_config([f"agent={agent}", f"protocol={old}"])
        b_cfg = compose_config([f"agent={agent}", f"protocol={new}"])
        for node in ("agent", "mapper", "planner", "detector", "sim"):
            a, b = (OmegaConf.to_container(c[node], resolve=True) for c in (a_cfg, b_cfg))
            if agent == "polo_2d" and node == "agent":
                for key, (va, vb) in keys.items():
                    assert a["scorer"].pop(key) == va and b["scorer"].pop(key) == vb, key
            assert a == b, (agent, node)
    table = compose_config(["experiment=paper_table", "+row=polo_2d"])
    assert table.agent.scorer.floor_is_obstacle is False
    assert table.agent.scorer.column_prob == "support"


def test_protocol_v9_and_the_paper_table():
    v8 = compose_config(["agent=polonet", "protocol=v8"])
    v9 = compose_config(["agent=polonet", "protocol=v9"])
    assert v9.agent.approach_reach == 0.9 and v9.mapper.p_min == 1e-4
    assert v8.agent.approach_reach is None and v8.mapper.p_min == 1e-6
    assert v8.agent.approach_guard and v8.agent.stop_at_rejected and v8.agent.spent_gain == 0.5
    assert v8.sim.success_cells == "any" and v8.agent.planner.fine_clearance
    assert v8.agent.scorer.checkpoint == "polonet_protocol_v6.pt"
    assert v8.mapper.checked_rule == "no_far_raise"
    v1 = compose_config(["agent=polo_r", "protocol=v1"])
    assert not v1.agent.approach_guard and v1.mapper.checked_for_good is None
    assert v1.agent.planner.resolution == 0.1 and v1.sim.success_cells == "navigable"
    assert compose_config(["agent=polo_r", "protocol=v3"]).agent.planner.resolution == 0.05
    table = compose_config(["experiment=paper_table", "+row=polonet_b5"])
    assert table.agent.look_around == "goals" and table.sim.success_cells == "any"
    assert table.agent.approach_reach == 0.9
    assert table.agent.scorer.checkpoint == "polonet_protocol_v6.pt"
    # the v1 table's rows, re-run as they were made
    old = compose_config(["experiment=paper_table", "+row=polonet_b5", "protocol=v1"])
    assert old.agent.look_around == "none" and old.agent.scorer.get("checkpoint") is None
    for exp in (["experiment=stall_ablation"], ["experiment=tune_polonet"]):
        cfg = compose_config(exp)
        assert cfg.agent.look_around == "none" and cfg.sim.success_cells == "navigable", exp
        assert cfg.agent.scorer.get("checkpoint") is None, exp  # the v1-labelled network


# -- agent.spent_gain ---------------------------------------------------------------------------
class _NearIsBest:
    """A scorer that, as POLoNet's learned floor does, predicts more exploration gain close to the
    room's centre (10 within 1 m of it) than anywhere else (4), whatever the map says."""

    uses_beta = True

    def select_candidates(self, mask, rng):
        return np.argwhere(mask)

    def sums(self, grid, candidates):
        x, y = grid.grid.cell_to_world(candidates[:, 0], candidates[:, 1])
        explore = np.where(np.hypot(x, y) < 1.0, 10.0, 4.0)
        return explore, np.zeros(len(candidates))


class _ScoredRoom(_OpenRoom):
    def scoring_grid(self, center_x, center_y, size=192):
        from polo.types import GridSpec2D, ScoringGrid

        g = GridSpec2D(-3.0, -3.0, 0.1, 60, 60)
        return ScoringGrid(state=np.ones((15, 60, 60), np.int8),
                           prob=np.zeros((15, 60, 60), np.float32), grid=g)


@pytest.mark.parametrize("spent_gain", [None, 0.5])
def test_spent_goals_end_the_loop_of_visits_that_observe_nothing(spent_gain):
    """Every visit in the fully explored room adds no area. Without spent goals the agent keeps
    choosing cells near the centre, where its scorer predicts gain; with them each visited cell's
    surroundings stop being goals and it leaves for the rest of the room within a few visits."""
    ag = make("agent", ["agent=polo_r"], scorer=_NearIsBest(), spent_gain=spent_gain,
              lazy_rescore=0, look_around="none")
    ag.reset(None, CAM)
    maps, pose = _ScoredRoom(), Pose(0.0, 0.0, 0.0)
    far = []
    for _ in range(8):
        pmap = ag._planning_map(maps, pose)
        goal = ag.select_goal(maps, pose, pmap,
                              ag.planner.distance_field(pmap, ag._robot_cell(pmap, pose)))
        far.append(math.hypot(*goal) >= 1.0)
        ag._goal = np.asarray(goal)
        pose = Pose(goal[0], goal[1], 0.0)  # reached
    assert any(far) == (spent_gain is not None)
    if spent_gain is not None:
        assert len(ag._spent) >= 2


# -- agent.stop_in_view ---------------------------------------------------------------------------
def _shelf_grid():
    """A 3 x 3 m crop of 10 cm voxels: free, with a shelf board at 0.7-0.8 m over x 0.6-1.4,
    y 1.0-2.0 (the object sits under it at (1.3, 1.5, 0.45))."""
    from polo.types import GridSpec2D, ScoringGrid

    state = np.full((15, 30, 30), ScoringGrid.FREE, np.int8)
    state[7, 10:20, 6:14] = ScoringGrid.OCCUPIED
    return ScoringGrid(state=state, prob=np.zeros((15, 30, 30), np.float32),
                       grid=GridSpec2D(0.0, 0.0, 0.1, 30, 30))


def test_line_of_sight_and_the_stand_point_that_sees_under_the_board():
    from polo.agents.standpoint import line_of_sight, stand_point

    grid, target = _shelf_grid(), np.array([1.3, 1.5, 0.45])
    eyes = np.array([[0.7, 1.5, 1.31],    # above the board: hidden
                     [2.1, 1.5, 1.31],    # beyond the board's open end: in view
                     [1.3, 2.9, 1.31]])   # the far side, over the board's edge: hidden
    assert line_of_sight(grid, eyes, target).tolist() == [False, True, False]
    free = lambda x, y: np.asarray(x) > 0.0  # noqa: E731 - every cell
    at = stand_point(grid, free, (0.7, 1.5), target, 1.31, reach=0.72)
    assert at is not None and at[0] > 1.5  # on the open side, within reach
    assert math.hypot(at[0] - 1.3, at[1] - 1.5) <= 0.72
    assert line_of_sight(grid, [[at[0], at[1], 1.31]], target)[0]
    assert stand_point(grid, lambda x, y: np.asarray(x) < 1.6, (0.7, 1.5), target, 1.31,
                       reach=0.72) is None  # the open side is not free: nowhere to stand


class _ShelfRoom(_OpenRoom):
    """_OpenRoom with the shelf of :func:`_shelf_grid` and the found object under its board."""

    def max_goal_probability(self):
        (x, y), p = max(self.goals.items(), key=lambda kv: kv[1])
        return p, np.array([x, y, 0.45])

    def scoring_grid(self, center_x, center_y, size=192):
        return _shelf_grid()


@pytest.mark.parametrize("in_view", [False, True])
def test_stop_in_view_walks_to_where_the_goal_is_in_view_before_stopping(in_view):
    ag = make("agent", ["agent=fbe"], stop_in_view=in_view)
    ag.reset(None, CAM)
    maps = _ShelfRoom()
    maps.goals = {(1.3, 1.5): 0.99}
    info = _act(ag, maps, Pose(0.7, 1.5, 0.0))  # 0.6 m away, the board between
    if not in_view:
        assert info.mode == "stop"
        return
    assert info.mode == "approach" and info.goal_xy[0] > 1.5
    stand = info.goal_xy
    assert _act(ag, maps, Pose(stand[0], stand[1], 0.0)).mode == "stop"  # there: stop
    ag.reset(None, CAM)
    assert _act(ag, maps, Pose(2.0, 1.5, 0.0)).mode == "stop"  # in view already: stop at once


class _CounterRoom(_OpenRoom):
    """_OpenRoom with an obstacle of radius 0.62 m around the found goal (a deep counter): after
    the planner's inflation no free cell lies within 0.72 m of it (the near ring), some within
    0.8 m."""

    def navigable_2d(self):
        yy, xx = np.mgrid[0:120, 0:120]
        wx, wy = self.grid.cell_to_world(yy, xx)
        return np.hypot(wx - 2.0, wy - 0.0) > 0.62, self.grid


@pytest.mark.parametrize("reach", [None, 0.9])
def test_approach_reach_takes_a_found_goal_whose_near_ring_is_blocked(reach):
    ag = make("agent", ["agent=fbe", "protocol=v8"], approach_reach=reach)
    ag.reset(None, CAM)
    maps = _CounterRoom()
    maps.goals = {(2.0, 0.0): 0.99}
    info = _act(ag, maps, Pose(0.0, 0.0, 0.0))
    if reach is None:  # the near ring is out of reach: the found goal is rejected at once
        assert info.mode != "approach" and len(ag._rejected) == 1
        return
    assert info.mode == "approach" and not ag._rejected
    path = np.asarray(info.path_xy)
    end = np.hypot(path[-1, 0] - 2.0, path[-1, 1])
    assert 0.7 <= end <= 0.9  # the path ends on the wide ring
    assert _act(ag, maps, Pose(1.15, 0.0, 0.0)).mode == "stop"  # 0.85 m: within reach
    ag.reset(None, CAM)
    assert _act(ag, maps, Pose(1.0, 0.0, 0.0)).mode == "approach"  # 1.0 m: beyond it


def test_approach_reach_keeps_the_near_ring_where_it_can_be_reached():
    ag = make("agent", ["agent=fbe", "protocol=v8"], approach_reach=0.9)
    ag.reset(None, CAM)
    maps = _OpenRoom()
    maps.goals = {(2.0, 0.0): 0.99}
    assert _act(ag, maps, Pose(0.0, 0.0, 0.0)).mode == "approach" and ag._wide is None
    assert _act(ag, maps, Pose(1.15, 0.0, 0.0)).mode == "approach"  # 0.85 m: not yet
    assert _act(ag, maps, Pose(1.25, 0.0, 0.0)).mode == "stop"  # 0.75 m: stop_distance
    assert compose_config(["agent=polonet", "protocol=v9"]).agent.approach_reach == 0.9
    assert compose_config(["agent=fbe", "protocol=v9"]).agent.approach_reach == 0.9
    assert compose_config(["agent=polo_r", "protocol=v8"]).agent.approach_reach is None
    with pytest.raises(ConfigError, match="agent.approach_reach"):
        make("agent", ["agent=fbe"], approach_reach=0.5)  # below stop_distance


class _BehindWallRoom(_OpenRoom):
    """The found goal on a deep counter (a disc of radius 0.62 m, blocked) against a wall at
    y = 1 m that ends at x = 2.5 m; the room in front of the wall is explored, the far side is
    not (unknown: free to the planner), so the near ring's free cells are all behind the wall."""

    def navigable_2d(self):
        yy, xx = np.mgrid[0:120, 0:120]
        wx, wy = self.grid.cell_to_world(yy, xx)
        wall = (np.abs(wy - 1.0) <= 0.05) & (wx < 2.5)
        return ~wall & ~((np.hypot(wx, wy - 0.7) <= 0.62) & (wy < 0.95)), self.grid

    def explored_2d(self):
        yy, xx = np.mgrid[0:120, 0:120]
        _, wy = self.grid.cell_to_world(yy, xx)
        return wy < 0.95, self.grid


@pytest.mark.parametrize("sources", ["any", "explored"])
def test_approach_sources_explored_never_plans_to_ring_cells_behind_a_wall(sources):
    ag = make("agent", ["agent=fbe", "protocol=v8"], approach_sources=sources)
    ag.reset(None, CAM)
    maps = _BehindWallRoom()
    maps.goals = {(0.0, 0.7): 0.99}
    info = _act(ag, maps, Pose(0.0, -2.0, np.pi / 2))
    if sources == "any":  # the path goes round the wall's end to the unknown far side
        assert info.mode == "approach"
        path = np.asarray(info.path_xy)
        assert path[-1, 1] > 1.05 and path[:, 0].max() > 2.4
        return
    assert info.mode != "approach" and len(ag._rejected) == 1  # no explored ring cell is free
    ag.reset(None, CAM)
    maps = _OpenRoom()
    maps.goals = {(2.0, 0.0): 0.99}
    info = _act(ag, maps, Pose(0.0, 0.0, 0.0))  # an explored ring: approached as before
    assert info.mode == "approach" and not ag._rejected
    assert compose_config(["agent=polo_r"]).agent.approach_sources == "any"
    assert compose_config(["agent=polo_r", "+arm=sources"]).agent.approach_sources == "explored"
    with pytest.raises(ConfigError, match="agent.approach_sources"):
        make("agent", ["agent=fbe"], approach_sources="unknown")


def _seen(s_goal: float, s_recp: float, pose: Pose):
    """A percept of the _OpenRoom: depth 2 m everywhere, goal scores ``s_goal`` in a 3 x 3 patch
    at the image centre, receptacle scores ``s_recp`` in the 11 x 11 patch around it."""
    from polo.types import Detection, Observation, Percept

    h, w = CAM.height, CAM.width
    goal, recp = np.zeros((h, w), np.float32), np.zeros((h, w), np.float32)
    cy, cx = h // 2, w // 2
    goal[cy - 1:cy + 2, cx - 1:cx + 2] = s_goal
    recp[cy - 5:cy + 6, cx - 5:cx + 6] = s_recp
    obs = Observation(depth=np.full((h, w), 2.0, np.float32),
                      instance_ids=np.zeros((h, w), np.int32), pose=pose)
    return Percept(obs=obs, detection=Detection(s_goal=goal, s_recp=recp), maps=None)


@pytest.mark.parametrize("score,support,found", [(0.9, 0.9, True), (0.8, 0.9, False),
                                                 (0.9, 0.0, False)])
def test_a_confident_detection_on_the_receptacle_is_a_found_goal(score, support, found):
    from polo.geometry import depth_to_points

    ag = make("agent", ["agent=fbe", "protocol=v8"], detection_target=0.85)
    ag.reset(None, CAM)
    maps, pose = _OpenRoom(), Pose(0.0, 0.0, 0.0)
    maps.goals = {(2.0, 2.0): 0.001}  # nothing found on the map
    percept = _seen(score, support, pose)
    percept.maps = maps
    ag.act(percept)
    h, w = CAM.height, CAM.width
    point = depth_to_points(np.full((h, w), 2.0), pose, CAM)[h // 2, w // 2]
    if not found:  # too weak, or not on a receptacle: the map alone decides
        assert ag.last_info.mode != "approach" and ag._det is None
        return
    assert ag.last_info.mode == "approach"
    assert np.allclose(ag.last_info.goal_xy, point[:2], atol=0.05)
    # the detected goal is kept when later frames do not see it, and stops the robot near it
    assert _act(ag, maps, pose).mode == "approach"
    near = Pose(float(point[0]) - 0.7, float(point[1]), 0.0)
    assert _act(ag, maps, near).mode == "stop"
    assert make("agent", ["agent=fbe"]).detection_target is None


def test_confirm_stop_waits_for_a_detection_of_the_found_goal():
    """``agent.confirm_stop``: within reach of a found voxel the agent STOPs on a frame whose
    detector scores a goal pixel at it; frames without one make it turn to look (mode
    ``confirm``), and after ``confirm_stop`` of them the target is set aside and not approached
    again while it is held, although its p stays >= p_stop. Without the option it STOPs at once."""
    from polo.agents.approach import CONFIRM_HOLD
    from polo.geometry import depth_to_points
    from polo.types import Detection, Observation, Percept

    h, w = CAM.height, CAM.width
    pose = Pose(0.0, 0.0, 0.0)
    depth = np.full((h, w), 0.9, np.float32)
    pts = depth_to_points(depth, pose, CAM)
    iy, ix = np.unravel_index(np.argmin(np.abs(pts[..., 2] - 0.75) + np.abs(pts[..., 1])), (h, w))
    gx, gy = (round(float(v), 3) for v in pts[iy, ix, :2])
    assert math.hypot(gx, gy) < 0.8  # within stop_distance: the STOP branch decides

    def act(ag, maps, score):
        goal = np.zeros((h, w), np.float32)
        goal[iy - 1:iy + 2, ix - 1:ix + 2] = score
        obs = Observation(depth=depth, instance_ids=np.zeros((h, w), np.int32), pose=pose)
        ag.act(Percept(obs=obs, detection=Detection(s_goal=goal, s_recp=np.ones_like(goal)),
                       maps=maps))
        return ag.last_info.mode

    maps = _OpenRoom()
    maps.goals = {(gx, gy): 0.99, (2.5, 2.5): 0.001}
    ag = make("agent", ["agent=fbe", "protocol=v8"])
    ag.reset(None, CAM)
    assert ag.confirm_stop is None and act(ag, maps, 0.0) == "stop"
    ag = make("agent", ["agent=fbe", "protocol=v8"], confirm_stop=3)
    ag.reset(None, CAM)
    modes = [act(ag, maps, 0.0) for _ in range(5)]
    assert modes[:3] == ["confirm"] * 3 and not {"confirm", "stop", "approach"} & set(modes[3:])
    assert len(ag._unconfirmed) == 1 and CONFIRM_HOLD > 5
    ag.reset(None, CAM)
    assert act(ag, maps, 0.9) == "stop"  # detected at the target: confirmed at once
    ag.reset(None, CAM)
    assert act(ag, maps, 0.0) == "confirm" and act(ag, maps, 0.9) == "stop"
    assert compose_config(["agent=polo_r", "+arm=confirm"]).agent.confirm_stop == 8
    with pytest.raises(ConfigError, match="agent.confirm_stop"):
        make("agent", ["agent=fbe"], confirm_stop=0)


def test_protocol_v12_is_v11_with_the_confirm_arm():
    """v12 (the default) is v11 with the confirm arm's three keys for every map agent, and the
    same config as the arm on top of v11 (an arm for map agents); the agents without a map are
    the same under both."""
    from omegaconf import OmegaConf

    changed = {("mapper", "unsupported_goal"): ("checked", "ignore"),
               ("mapper", "detected_miss_scale"): (1.0, 0.1),
               ("agent", "confirm_stop"): (None, 8)}
    for agent in AGENTS:
        v11, v12 = (compose_config([f"agent={agent}", f"protocol={p}"]) for p in ("v11", "v12"))
        arm = compose_config([f"agent={agent}", "protocol=v11", "+arm=confirm"])
        for node in ("agent", "mapper", "planner", "detector", "sim"):
            a, b, c = (OmegaConf.to_container(x[node], resolve=True) for x in (v11, v12, arm))
            if node != "agent" or "confirm_stop" in a:  # the arm is for map agents
                assert b == c, (agent, node)
            for (n, key), (va, vb) in changed.items():
                if n == node and key in a:
                    assert a.pop(key) == va and b.pop(key) == vb, (agent, key)
            assert a == b, (agent, node)
    assert compose_config(["agent=polonet"]).agent.confirm_stop == 8  # v12 is the default
    table = compose_config(["experiment=paper_table", "+row=polonet_b5"])  # v11's, until v12's
    assert table.agent.confirm_stop is None  # table is whole (docs/results/test200_v12)


def test_the_memory_arm_is_the_confirm_arm_with_remembered_support():
    """``+arm=memory`` is ``+arm=confirm`` with ``mapper.support_memory=0.15`` and nothing else;
    every protocol up to the default leaves the option off."""
    from omegaconf import OmegaConf

    base = ["experiment=stall_ablation", "protocol=v11", "agent=polonet", "detector=detic_like"]
    confirm, memory = (OmegaConf.to_container(compose_config([*base, f"+arm={a}"]), resolve=True)
                       for a in ("confirm", "memory"))
    assert confirm["mapper"].pop("support_memory") == 0.0
    assert memory["mapper"].pop("support_memory") == 0.15
    for cfg in (confirm, memory):
        cfg["runner"].pop("labels")
        cfg.pop("hydra")
        cfg["runner"]["mapper"].pop("support_memory", None)
    assert confirm == memory
    for p in ("v1", "v2", "v11", "v12"):
        assert compose_config(["agent=polo_r", f"protocol={p}"]).mapper.support_memory == 0.0
    share = compose_config([*base, "+arm=memory_share"]).mapper  # memory, seen often enough
    assert (share.support_memory, share.support_memory_share, share.support_memory_frames) == (
        0.15, 0.34, 2)
