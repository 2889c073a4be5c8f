"""Results files and episode metrics."""

import json
import math
import warnings

import numpy as np
import pytest

from polo.errors import ConfigError, DataFileError, check_range
from polo.metrics.episode import aggregate, is_success, mean_ci95, per_distance, spl
from polo.results import append_jsonl, read_jsonl
from polo.types import EpisodeTruth, GridSpec2D, Pose


def test_jsonl_roundtrip_and_corrupt_trailing_line(tmp_path):
    p = tmp_path / "episodes.jsonl"
    for i in range(3):
        append_jsonl(p, {"episode_id": f"e{i}", "x": np.float32(i), "nan": float("nan")})
    with open(p, "a") as f:
        f.write('{"episode_id": "e3", "x": ')  # a crash mid-write
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        recs, bad = read_jsonl(p, repair=True)
    assert [r["episode_id"] for r in recs] == ["e0", "e1", "e2"]
    assert recs[0]["nan"] is None
    assert bad == [4]
    assert any("corrupt trailing line 4" in str(x.message) for x in w)
    # repaired: appending goes on cleanly
    append_jsonl(p, {"episode_id": "e3"})
    recs, bad = read_jsonl(p)
    assert [r["episode_id"] for r in recs] == ["e0", "e1", "e2", "e3"] and bad == []


def test_jsonl_corrupt_middle_line_is_an_error(tmp_path):
    p = tmp_path / "episodes.jsonl"
    p.write_text(json.dumps({"a": 1}) + "\nGARBAGE\n" + json.dumps({"a": 2}) + "\n")
    with pytest.raises(DataFileError, match="line 2"):
        read_jsonl(p)


def test_spl_and_per_distance():
    assert spl(True, 5.0, 10.0) == 0.5
    assert spl(True, 5.0, 4.0) == 1.0  # never above 1
    assert spl(False, 5.0, 5.0) == 0.0
    assert per_distance(10.0, 4.0) == 2.5
    assert per_distance(10.0, 0.0) == 0.0


def test_ci95_matches_t_interval():
    x = [0.0, 1.0, 1.0, 0.0, 1.0]
    m, h = mean_ci95(x)
    assert m == pytest.approx(0.6)
    sem = np.std(x, ddof=1) / math.sqrt(5)
    assert h == pytest.approx(2.776445 * sem, rel=1e-4)
    agg = aggregate([{"success": 1.0, "spl": 0.5}, {"success": 0.0, "spl": 0.0}],
                    keys=("success", "spl"))
    assert agg["n"] == 2 and agg["success"]["mean"] == 0.5


def test_success_needs_stop_inside_region():
    g = GridSpec2D(0.0, 0.0, 0.1, 10, 10)
    region = np.zeros((10, 10), bool)
    region[5, 5] = True
    truth = EpisodeTruth(grid=g, navigable=np.ones((10, 10), bool), floor=np.ones((10, 10), bool),
                         success_region=region, geodesic=np.zeros((10, 10)),
                         goal_instance_ids=(1,), goal_positions=np.zeros((1, 3)),
                         promising_surfaces=())
    assert is_success(truth, Pose(0.55, 0.55, 0.0), True)
    assert not is_success(truth, Pose(0.55, 0.55, 0.0), False)
    assert not is_success(truth, Pose(0.15, 0.55, 0.0), True)
    assert not is_success(truth, Pose(5.0, 5.0, 0.0), True)  # outside the grid


def test_check_range_names_the_key():
    with pytest.raises(ConfigError, match=r"sim.forward_step: -0.25 is outside \(0, inf\]"):
        check_range("sim.forward_step", -0.25, 0, lo_open=True)
    with pytest.raises(ConfigError, match="expected a number"):
        check_range("x", "abc", 0)


def test_softspl_and_distance_to_goal_follow_habitat():
    from types import SimpleNamespace

    from polo.metrics.episode import distance_to_goal, soft_spl

    # SoftSPL: progress (1 - d_T / d_0, at least 0) times d_0 / max(d_0, path length)
    assert soft_spl(0.0, 4.0, 8.0) == pytest.approx(0.5)  # at the goal: SPL's value
    assert soft_spl(1.0, 4.0, 4.0) == pytest.approx(0.75)  # three quarters of the way, straight
    assert soft_spl(6.0, 4.0, 10.0) == 0.0  # ended farther than it started
    assert soft_spl(math.inf, 4.0, 10.0) == 0.0 and soft_spl(3.0, 0.0, 5.0) == 1.0
    # distance_to_goal: the geodesic field at the final cell; off the field, the nearest finite
    # value within 0.3 m plus that offset
    geo = np.full((10, 10), np.inf)
    geo[:, :5] = np.arange(5)[None, ::-1] * 0.1  # 0.4 m at column 0 ... 0.0 m at column 4
    truth = SimpleNamespace(grid=GridSpec2D(0.0, 0.0, 0.1, 10, 10), geodesic=geo)
    assert distance_to_goal(truth, Pose(0.05, 0.05, 0.0)) == pytest.approx(0.4)
    assert distance_to_goal(truth, Pose(0.65, 0.05, 0.0)) == pytest.approx(0.2)  # 2 cells off
    assert distance_to_goal(truth, Pose(0.95, 0.05, 0.0)) == math.inf  # nothing within 0.3 m
