"""Each row of one table against the same row of another, paired on their common episodes.

    python scripts/old_new.py docs/results/test200 docs/results/test200_v1

One line per row both dirs hold (``episodes_<row>.jsonl.gz``): success new and old, the paired
difference (Newcombe 95% interval, episodes won / lost, exact McNemar p), stalled episodes, SPL
and E/D (ratio of sums) new and old (:func:`polo.metrics.ablation.old_new_markdown`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def read_rows(d: Path) -> dict[str, list[dict]]:
    """The records of each ``episodes_<row>.jsonl.gz`` of ``d``, by row name."""
    from polo.results import read_records

    return {p.name.removeprefix("episodes_").removesuffix(".jsonl.gz"): read_records(p)
            for p in sorted(d.glob("episodes_*.jsonl.gz"))}


def main(argv: list[str] | None = None) -> int:
    from polo.errors import PoloError
    from polo.metrics.ablation import old_new_markdown

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("new", type=Path)
    ap.add_argument("old", type=Path)
    args = ap.parse_args(argv)
    try:
        new, old = read_rows(args.new), read_rows(args.old)
    except PoloError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not set(new) & set(old):
        print(f"error: no row archive is in both {args.new} and {args.old}", file=sys.stderr)
        return 2
    print(old_new_markdown(new, old), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
