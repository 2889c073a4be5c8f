"""Re-run committed episodes on this machine and compare them with the records, row by row.

    python scripts/verify_records.py docs/results/test200 --episodes 5
    python scripts/verify_records.py docs/results/test200 --rows fbe polonet_b5 --episodes 2

For every ``episodes_<row>.jsonl.gz`` the row's config is composed as its sweep composed it
(``experiment=paper_table +row=<row>``; ``--base`` for others), its hash checked against the
archive's, the first N episodes of its split re-run and every field compared but timings and
code / machine identity (:mod:`polo.verify`). One line per row; exit 1 on any difference or row
that could not be checked, 2 on bad input.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv: list[str] | None = None) -> int:
    from polo.errors import PoloError
    from polo.provenance import runtime
    from polo.tools import error
    from polo.verify import archives, check_archive

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results_dir", help="a directory of episodes_<row>.jsonl.gz archives")
    ap.add_argument("--episodes", type=int, default=5, help="episodes per row (default 5)")
    ap.add_argument("--rows", nargs="*", help="only these rows (default: every archive)")
    ap.add_argument("--base", nargs="*", default=["experiment=paper_table"],
                    help="overrides the rows were swept with (default: experiment=paper_table)")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        return error("--episodes must be at least 1")
    try:
        paths = archives(args.results_dir, args.rows)
    except PoloError as exc:
        return error(str(exc))
    rt = runtime()
    print(f"machine: {rt['cpu']['model']} ({rt['cpu']['llvm_target']}; "
          f"{', '.join(rt['cpu']['flags']) or 'no listed flags'}), torch "
          f"{rt['versions']['torch']}, numba {rt['versions']['numba']}", flush=True)
    bad = 0
    for path in paths:
        try:
            check = check_archive(path, args.episodes, base=args.base)
            line, ok = check.line(), check.ok
        except PoloError as exc:  # a corrupt or unreadable archive: this row's verdict
            line, ok = f"{path.name}: NOT CHECKED: {exc}", False
        print(line, flush=True)
        bad += not ok
    print(f"{len(paths) - bad} of {len(paths)} rows reproduced", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
