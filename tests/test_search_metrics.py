"""Outcome and stall metrics (polo.metrics.search), the table's outcome section, the step trace
(polo.trace) and its calibration command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from polo.metrics import search  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_longest_no_gain_is_the_longest_stretch_gaining_under_one_square_metre():
    assert search.longest_no_gain([]) == 0 and search.longest_no_gain([3.0]) == 0
    assert search.longest_no_gain([0.0] * 10) == 9
    assert search.longest_no_gain([0, 2, 4, 6]) == 0
    # steps 1..4 gain 0.7 (< 1); from step 0, step 3 is exactly 1.0 (a gain)
    assert search.longest_no_gain([0.0, 0.5, 0.9, 1.0, 1.2, 5.0]) == 3
    # a brute-force reference on random non-decreasing curves
    rng = np.random.default_rng(0)
    for _ in range(50):
        c = np.cumsum(rng.exponential(0.2, 60) * (rng.random(60) < 0.5))
        ref = max(j - i for i in range(len(c)) for j in range(i, len(c)) if c[j] - c[i] < 1.0)
        assert search.longest_no_gain(c) == ref


def test_a_stall_is_trapped_or_exhausted_by_the_floor_it_began_with():
    grow = list(np.linspace(0.0, 40.0, 101))
    trapped = {"explored_curve": grow + [40.0] * 400, "floor_area": 100.0}
    exhausted = {"explored_curve": [2 * v for v in grow] + [80.0] * 400, "floor_area": 90.0}
    assert search.stall_start(trapped["explored_curve"]) == 98  # 39.2 m²: < 1 m² to come
    assert search.stall_kind(trapped) == "trapped"  # 40 of 100 m² when it began
    assert search.stall_kind(exhausted) == "exhausted"  # 80 of 90 m² (>= 85%)
    assert search.stall_kind({**trapped, "floor_area": None}) is None  # older records
    assert search.stall_kind({"explored_curve": grow, "floor_area": 50.0}) is None  # no stall
    s = search.summarise([trapped, exhausted, {**trapped, "floor_area": None}])
    assert (s["stalled"], s["stalled_trapped"], s["stalled_exhausted"]) == (3, 1, 1)


def test_outcomes_and_distance_bins():
    assert search.outcome({"success": 1.0, "called_stop": True}) == "success"
    assert search.outcome({"success": 0.0, "called_stop": False}) == "timeout"
    assert search.outcome({"success": 0.0, "called_stop": True,
                           "stop_reason": "found"}) == "wrong_stop"
    assert search.outcome({"success": 0.0, "called_stop": True,
                           "stop_reason": "nothing_left"}) == "gave_up"
    assert search.outcome({"success": 0.0, "called_stop": True}) == "wrong_stop"  # older records
    assert [search.distance_bin(d) for d in (0.0, 5.9, 6.0, 13.9, 14.0, 40.0)] == [
        "0-6", "0-6", "6-10", "10-14", "14+", "14+"]
    assert search.stop_reason("stop") == "found" and search.stop_reason("done") == "nothing_left"
    assert search.stop_reason(None) == "policy"


def test_summary_counts_stalls_outcomes_and_success_by_distance():
    flat = [1.0] * 400
    recs = [
        {"success": 1.0, "called_stop": True, "explored_curve": list(range(50)),
         "shortest_path": 3.0},
        {"success": 0.0, "called_stop": False, "explored_curve": [1.0, *flat],
         "shortest_path": 15.0},
        {"success": 0.0, "called_stop": True, "stop_reason": "nothing_left",
         "explored_curve": [0.0, 10.0], "shortest_path": 16.0},
    ]
    s = search.summarise(recs)
    assert s["outcomes"] == {"success": 1, "wrong_stop": 0, "gave_up": 1, "timeout": 1}
    assert s["stalled"] == 1
    assert s["success_by_distance"] == {"0-6": {"successes": 1, "n": 1},
                                        "14+": {"successes": 0, "n": 2}}
    assert s["explored_at_250"] == pytest.approx((49 + 1.0 + 10.0) / 3)


def test_records_summary_and_table_carry_the_search_metrics(tmp_path):
    from polo.metrics.report import to_csv, to_markdown
    from polo.metrics.table import build_table

    run_dir = tmp_path / "sweep" / "+row=fbe"
    r = subprocess.run([sys.executable, "run.py", "agent=fbe", "runner.episodes=2",
                        "runner.max_steps=30", "runner.trace=true", f"hydra.run.dir='{run_dir}'"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    recs = [json.loads(x) for x in (run_dir / "episodes.jsonl").read_text().splitlines()]
    for rec in recs:
        assert rec["outcome"] == "timeout" and rec["stop_reason"] is None
        assert rec["longest_no_gain"] == search.longest_no_gain(rec["explored_curve"])
        assert rec["stalled"] is False and rec["explored_at_1000"] == rec["explored_curve"][-1]
        assert rec["stall_kind"] is None and 20.0 < rec["floor_area"] < 400.0
        assert rec["selections"] >= 1 and Path(rec["trace"]).is_file()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["search"]["outcomes"]["timeout"] == 2
    table = build_table(tmp_path / "sweep")
    md = to_markdown(table)
    assert "## Outcomes and stalls" in md
    line = next(x for x in md.split("## Outcomes and stalls")[1].splitlines()
                if x.startswith("| fbe"))
    assert "| 2 (100%) |" in line  # two timeouts
    csv = to_csv(table)
    assert "outcome_timeout" in csv.splitlines()[0] and "stalled" in csv.splitlines()[0]


def test_the_trace_records_every_selection_and_what_it_observed(tmp_path):
    from polo.trace import calibration, read_trace

    run_dir = tmp_path / "run"
    # protocol v1: no look-around, so the first goal is chosen at step 0
    r = subprocess.run([sys.executable, "run.py", "agent=polo_r", "runner.episodes=1",
                        "runner.max_steps=60", "runner.trace=true", "detector=gt", "protocol=v1",
                        f"hydra.run.dir={run_dir}"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    rec = json.loads((run_dir / "episodes.jsonl").read_text().splitlines()[0])
    trace = read_trace(rec["trace"])
    sel = trace["selections"]
    assert trace["episode_id"] == rec["episode_id"] and len(sel) == rec["selections"] >= 2
    steps = [s["step"] for s in sel]
    assert steps == sorted(steps) and steps[0] == 0
    assert sum(s["steps"] for s in sel) == rec["steps"] - steps[0]
    for s in sel:
        assert s["kind"] in ("full", "lazy", "fallback")
        assert s["explore"] >= 0 and s["exploit"] >= 0 and s["observed"] >= 0
        assert np.isfinite(s["path_cost"]) and s["walked"] >= 0
    assert sel[0]["observed"] > 0  # the first goal always shows something new
    # the trace is only an observer: the same episode without it is the same episode
    plain = tmp_path / "plain"
    r = subprocess.run([sys.executable, "run.py", "agent=polo_r", "runner.episodes=1",
                        "runner.max_steps=60", "detector=gt", "protocol=v1",
                        f"hydra.run.dir={plain}"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    other = json.loads((plain / "episodes.jsonl").read_text().splitlines()[0])
    for k in ("final_pose", "explored_curve", "path_length", "success"):
        assert other[k] == rec[k]
    # the calibration command reads it back
    (row,) = calibration([run_dir])
    assert row["selections"] == len(sel) and -1 <= row["spearman"] <= 1
    out = tmp_path / "cal.png"
    r = subprocess.run([sys.executable, "scripts/trace_calibration.py", str(run_dir), "--out",
                        str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and out.stat().st_size > 1000 and "Spearman" in r.stdout
    r = subprocess.run([sys.executable, "scripts/trace_calibration.py", str(plain)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "runner.trace=true" in r.stderr


def test_give_up_counterfactual_ends_exhausted_searches_only(tmp_path):
    """``scripts/give_up.py``: a search that stays flat with the floor explored is ended N steps
    into the flat stretch (its late success lost, its stall gone); a trapped one (half the floor)
    and a quick success are left as recorded."""
    import gzip
    import json

    from polo.tools.give_up import cut_step, give_up, main

    def rec(curve, steps, success):
        return {"explored_curve": curve, "floor_area": 100.0, "steps": steps, "success": success}

    rise = list(np.linspace(0, 99, 101))
    exhausted = rec(rise + [99.0] * 1149, 1250, 1.0)  # found at the end, after 1,149 flat steps
    trapped = rec(list(np.linspace(0, 50, 101)) + [50.0] * 1149, 1250, 0.0)
    quick = rec(rise[:60], 60, 1.0)
    assert cut_step(exhausted, 299) == 99 + 299  # the stretch begins where the rise gains < 1 m²
    assert cut_step(trapped, 299) is None and cut_step(quick, 299) is None
    g = give_up([exhausted, trapped, quick], 299)
    assert (g["success"], g["success_cut"], g["stalled"], g["stalled_cut"], g["ended"]) == \
        (2, 1, 2, 1, 1)
    with gzip.open(tmp_path / "episodes_row.jsonl.gz", "wt") as f:
        for r in (exhausted, trapped, quick):
            f.write(json.dumps(r) + "\n")
    assert main([str(tmp_path), "--steps", "299", "--out", str(tmp_path / "g.md")]) == 0
    assert "| row | 3 | 2 | 2 | 1 / 1 (1) / 1 |" in (tmp_path / "g.md").read_text()
    assert main([str(tmp_path), "--steps", "x"]) == 2
    assert main([str(tmp_path / "none")]) == 2
