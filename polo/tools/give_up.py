"""What ending the exhausted searches would cost: per row, an agent that gave up (a failed STOP)
as soon as a no-gain stretch of N steps began with the house's floor mostly explored.

    python scripts/give_up.py docs/results/test200
    python scripts/give_up.py docs/results/test200 --steps 299,200 --out give_up.md

A counterfactual read off the records alone (``explored_curve``, ``floor_area``, ``success``,
``steps``), exact for the steps before the cut, since the agent's behaviour up to it is the
recorded one: the cut is the first step i + N at which the stretch from i has gained less than
1 m² over N steps while at least 85% of the floor was explored at i (the *exhausted* stall's rule
of :mod:`polo.metrics.search`); a success recorded after the cut is lost, and the stalls are
counted again on the curve up to the cut. The rule knows the truth's floor area, which no agent
does: it bounds from above what any give-up rule of the agent's own could save.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def cut_step(record: dict, n: int) -> int | None:
    """The step at which the give-up rule of the module docstring ends ``record`` (None: never
    before its own end)."""
    from polo.metrics.search import EXHAUSTED_FRACTION, STALL_GAIN, _no_gain_runs

    curve = np.maximum.accumulate(np.asarray(record.get("explored_curve") or [], float))
    floor = record.get("floor_area")
    runs = _no_gain_runs(curve, STALL_GAIN)
    if not runs.size or not floor:
        return None
    hit = np.flatnonzero((runs >= n) & (curve >= EXHAUSTED_FRACTION * float(floor)))
    if not hit.size or int(hit[0]) + n >= int(record["steps"]):
        return None
    return int(hit[0]) + n


def give_up(records: list[dict], n: int) -> dict:
    """Successes and stalled episodes of ``records`` as recorded and under the rule at ``n``."""
    from polo.metrics.search import STALL_STEPS, longest_no_gain

    out = {"n": len(records), "success": 0, "stalled": 0, "success_cut": 0, "stalled_cut": 0,
           "ended": 0}
    for r in records:
        won = float(r.get("success", 0.0)) >= 1.0
        curve = r.get("explored_curve") or []
        out["success"] += won
        out["stalled"] += longest_no_gain(curve) >= STALL_STEPS
        cut = cut_step(r, n)
        if cut is not None:
            out["ended"] += 1
            won, curve = False, curve[: cut + 1]
        out["success_cut"] += won
        out["stalled_cut"] += longest_no_gain(curve) >= STALL_STEPS
    return out


def markdown(rows: dict[str, list[dict]], steps: list[int]) -> str:
    lines = ["| row | n | success | stalled | " + " | ".join(
        f"give up after {n}: ended / success (lost) / stalled" for n in steps) + " |",
        "|---" * (4 + len(steps)) + "|"]
    for name, recs in rows.items():
        gs = [give_up(recs, n) for n in steps]
        cells = [f"{g['ended']} / {g['success_cut']} ({g['success'] - g['success_cut']})"
                 f" / {g['stalled_cut']}" for g in gs]
        lines.append(f"| {name} | {gs[0]['n']} | {gs[0]['success']} | {gs[0]['stalled']} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from polo.errors import PoloError
    from polo.tools.old_new import read_rows

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="a folder of episodes_<row>.jsonl.gz")
    ap.add_argument("--steps", default="299,250,200",
                    help="comma-separated N, the steps without gain before giving up "
                         "(default %(default)s)")
    ap.add_argument("--out", type=Path, help="also write the table here")
    args = ap.parse_args(argv)
    try:
        steps = [int(s) for s in args.steps.split(",")]
    except ValueError:
        print(f"error: --steps takes comma-separated integers, not {args.steps!r}", file=sys.stderr)
        return 2
    if not steps or min(steps) < 1:
        print("error: --steps must be positive", file=sys.stderr)
        return 2
    if not any(args.dir.glob("episodes_*.jsonl.gz")):
        print(f"error: no episodes_*.jsonl.gz in {args.dir}", file=sys.stderr)
        return 2
    try:
        rows = read_rows(args.dir)
    except PoloError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = markdown(rows, steps)
    print(text, end="")
    if args.out is not None:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
