"""The stall ablation's table from a sweep dir of ``experiment=stall_ablation`` runs (or a folder
of published ``episodes_*.jsonl.gz``): each arm against the baseline, paired, per agent and
detector. Writes ``ablation.md`` into the dir (or ``--out``) and prints it.

    python scripts/stall_ablation.py multirun/stall_ablation
    python scripts/stall_ablation.py DIR --rejudge v8:v7:navigable   # + arm v7 from v8's runs
    python scripts/stall_ablation.py DIR --baseline floor2d   # pair against another arm

``--rejudge FROM:TO:CELLS`` adds arm TO: the records of arm FROM judged with
``sim.success_cells=CELLS`` (exact where the arms differ only in that setting: the agent never
sees it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _with_floor(records: list[dict]) -> list[dict]:
    """``records``, a missing ``floor_area`` filled from the default simulator's houses."""
    from polo.metrics.ablation import with_floor_areas

    if all(r.get("floor_area") is not None for r in records):
        return records
    from hydra.utils import instantiate

    from polo.config import compose

    return with_floor_areas(records, instantiate(compose([], hydra_config=False).sim).floor_area)


def _rejudge(records: list[dict], spec: str) -> list[dict]:
    """``records`` plus arm TO of ``spec`` = ``FROM:TO:CELLS`` (see the module docstring)."""
    from hydra.utils import instantiate

    from polo.config import compose
    from polo.metrics.ablation import rejudged
    from polo.types import Pose

    src, dst, cells = spec.split(":")
    pick = [r for r in records if r.get("arm") == src]
    if not pick:
        return records
    sim = instantiate(compose([f"sim.success_cells={cells}"], hydra_config=False).sim)
    specs = {}
    for split in sorted({r["split"] for r in pick}):
        want = {r["episode_id"] for r in pick if r["split"] == split}
        count = len(want)
        while True:  # the runs took the split's first N episodes: list until all are found
            found = {ep.episode_id: ep for ep in sim.episodes(split, count)}
            if want <= set(found) or count > 100_000:
                break
            count *= 2
        specs.update({k: found[k] for k in want if k in found})

    def succeeded(r):
        sim.reset(specs[r["episode_id"]])
        return sim.in_success_region(Pose(*r["final_pose"]))

    others = [r for r in records if r.get("arm") != dst]
    return others + rejudged(pick, succeeded, dst, cells)


def main(argv: list[str] | None = None) -> int:
    from polo.errors import PoloError
    from polo.metrics.ablation import ablation_markdown, ablation_rows, baseline_arms
    from polo.results import read_jsonl, read_records, write_text_atomic

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path)
    ap.add_argument("--out", type=Path, help="markdown file (default <sweep_dir>/ablation.md)")
    ap.add_argument("--publish", type=Path, metavar="DIR",
                    help="also write the records as DIR/episodes_<agent>_<detector>_<arm>.jsonl.gz "
                         "(merged with what DIR holds) and the table as DIR/ablation.md")
    ap.add_argument("--rejudge", action="append", default=[], metavar="FROM:TO:CELLS",
                    help="add arm TO: arm FROM's records judged with sim.success_cells=CELLS")
    ap.add_argument("--baseline", default="baseline", metavar="ARM",
                    help="the arm every other arm is paired against (default: baseline); a "
                         "comma-separated list names one per agent and detector (the first "
                         "of them each ran)")
    ap.add_argument("--no-floor", action="store_true",
                    help="do not fill a missing floor_area from the houses (no stall kinds then)")
    args = ap.parse_args(argv)
    if not args.sweep_dir.is_dir():
        print(f"error: {args.sweep_dir}: no such directory", file=sys.stderr)
        return 2
    records = []
    try:
        for f in sorted(args.sweep_dir.rglob("episodes.jsonl")):
            records += read_jsonl(f)[0]
        for f in sorted(args.sweep_dir.glob("episodes*.jsonl.gz")):
            records += read_records(f)
    except PoloError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not args.no_floor:
        records = _with_floor(records)
    for spec in args.rejudge:
        if spec.count(":") != 2 or spec.split(":")[2] not in ("navigable", "any"):
            print(f"error: --rejudge {spec}: expected FROM:TO:CELLS, CELLS navigable or any",
                  file=sys.stderr)
            return 2
        records = _rejudge(records, spec)
    if args.publish is not None:
        from polo.metrics.ablation import publish

        for path, n in publish(records, args.publish):
            print(f"{path}: {n} episodes")
        records = [r for f in sorted(args.publish.glob("episodes_*.jsonl.gz"))
                   for r in read_records(f)]
        if not args.no_floor:
            records = _with_floor(records)
        args.out = args.out or args.publish / "ablation.md"
    rows = ablation_rows(records, args.baseline)
    if rows and not any(r["arm"] in baseline_arms(args.baseline) for r in rows):
        print(f"error: {args.sweep_dir}: no records of the baseline arm {args.baseline!r} "
              f"(arms: {', '.join(sorted({r['arm'] for r in rows}))})", file=sys.stderr)
        return 2
    if not rows:
        print(f"error: {args.sweep_dir}: no records with an arm (runner.labels.arm)",
              file=sys.stderr)
        return 2
    md = ablation_markdown(rows, baseline=args.baseline)
    out = args.out or args.sweep_dir / "ablation.md"
    write_text_atomic(out, md)
    print(md, end="")
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
