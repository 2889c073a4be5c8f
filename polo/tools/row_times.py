"""How long each published row took: the sum of its episodes' wall times, and the same with
paused episodes corrected.

    python scripts/row_times.py docs/results/test200

An episode whose speed (steps per second) is below a fifth of its row's median was paused, not slow
(another job took the core, or the machine slept): its time is counted at the row's median speed
instead. Both sums are printed, with how many episodes were corrected. The times are those of
one job on a shared machine (the published rows ran 2-4 jobs on 2 cores), so upper bounds of one
core's time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from polo.results import read_records

PAUSED = 0.2  # an episode below this share of its row's median speed was paused


def row_time(records: list[dict]) -> tuple[float, float, int, float]:
    """(raw seconds, corrected seconds, episodes corrected, median episode seconds)."""
    walls = [float(r["wall_time_s"]) for r in records]
    speeds = [int(r["steps"]) / w for r, w in zip(records, walls, strict=True) if w > 0]
    median = statistics.median(speeds)
    corrected, n = 0.0, 0
    for r, w in zip(records, walls, strict=True):
        if w > 0 and int(r["steps"]) / w < PAUSED * median:
            corrected += int(r["steps"]) / median
            n += 1
        else:
            corrected += w
    return sum(walls), corrected, n, statistics.median(walls)


def _fmt(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 5400 else f"{seconds / 60:.0f} min"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results_dir", type=Path, help="a dir of episodes_<row>.jsonl.gz archives")
    args = ap.parse_args(argv)
    files = sorted(args.results_dir.glob("episodes_*.jsonl.gz"))
    if not files:
        print(f"error: no episodes_<row>.jsonl.gz in {args.results_dir}", file=sys.stderr)
        return 2
    print("| row | episodes | sum of episode times | paused episodes corrected | corrected sum "
          "| median episode |")
    print("| --- | --- | --- | --- | --- | --- |")
    for f in files:
        recs = read_records(f)
        raw, corrected, n, median = row_time(recs)
        row = f.name[len("episodes_"):-len(".jsonl.gz")]
        print(f"| {row} | {len(recs)} | {_fmt(raw)} | {n} | {_fmt(corrected)} | {median:.1f} s |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
