"""Predicted against realised exploration gain of every goal chosen, per run (the score's
calibration), from the step traces of ``runner.trace=true`` runs.

    python scripts/trace_calibration.py outputs/eval/a outputs/eval/b --out calibration.png

Prints one line per run dir (selections, Spearman rank correlation, median voxels observed per
goal, share of goals that observed almost nothing) and writes the scatter plot.
"""

from __future__ import annotations

import argparse


def main(argv: list[str] | None = None) -> int:
    from polo.errors import PoloError
    from polo.tools import error
    from polo.trace import calibration, plot_calibration

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dirs", nargs="+", help="eval run dirs with traces/")
    ap.add_argument("--labels", nargs="*", help="a label per run dir (default: its name)")
    ap.add_argument("--out", default="calibration.png", help="plot file (default calibration.png)")
    args = ap.parse_args(argv)
    if args.labels and len(args.labels) != len(args.run_dirs):
        return error("--labels needs one label per run dir")
    try:
        rows = calibration(args.run_dirs, args.labels)
    except PoloError as exc:
        return error(str(exc))
    for r in rows:
        print(f"{r['label']}: {r['episodes']} episodes, {r['selections']} goals, Spearman "
              f"{r['spearman']:.3f}, median observed {r['median_observed']:.0f} voxels, "
              f"{100 * r['idle_share']:.0f}% of goals observed almost nothing")
    plot_calibration(rows, args.out)
    print(f"plot: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
