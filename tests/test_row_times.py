"""scripts/row_times.py: a row's time from its records, paused episodes counted at the median
speed."""

import gzip
import json

import pytest


def _script():
    from polo.tools import row_times

    return row_times


def test_paused_episode_is_counted_at_the_median_speed(tmp_path, capsys):
    m = _script()
    # 10 steps/s each, except one episode that waited 1,000 s for a core
    recs = [{"episode_id": f"e{i}", "steps": 100, "wall_time_s": 10.0} for i in range(4)]
    recs.append({"episode_id": "e4", "steps": 100, "wall_time_s": 1000.0})
    recs.append({"episode_id": "e5", "steps": 100, "wall_time_s": 30.0})  # slow, not paused
    raw, corrected, n, median = m.row_time(recs)
    assert raw == pytest.approx(1070.0) and n == 1
    assert corrected == pytest.approx(70.0 + 10.0) and median == pytest.approx(10.0)
    with gzip.open(tmp_path / "episodes_fbe.jsonl.gz", "wt") as f:
        f.writelines(json.dumps(r) + "\n" for r in recs)
    assert m.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| fbe | 6 | 18 min | 1 | 1 min | 10.0 s |" in out
    assert m.main([str(tmp_path / "none")]) == 2
