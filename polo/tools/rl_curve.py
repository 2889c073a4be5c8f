"""The RL baseline's learning curve from committed training logs (``runner=train_rl``'s
``train_log.jsonl``): BC and PPO phases marked, other runs from the same start drawn dashed.

    python scripts/rl_curve.py docs/results/rl/train_log_v4_ppo_stop_learn.jsonl \
        --label "PPO learns STOP (ppo_stop=learn)" \
        --other "cloned STOP kept (ppo_stop=bc)=docs/results/rl/train_log_v4_ppo_stop_bc.jsonl" \
        --title "RL version 4: cloning (shipped), then two PPO fine-tunings" \
        --out docs/rl_training_curve.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from polo.rl.curves import plot_training_curve


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log", type=Path, help="train_log.jsonl of the run drawn solid")
    ap.add_argument("--label", default="", help="name of that run in the legend")
    ap.add_argument("--other", action="append", default=[], metavar="LABEL=LOG",
                    help="another run's log, drawn dashed (repeatable)")
    ap.add_argument("--title", default="")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    others = {}
    for item in a.other:
        name, sep, path = item.rpartition("=")
        if not sep or not name:
            ap.error(f"--other {item!r}: expected LABEL=LOG")
        others[name] = Path(path)
    for p in [a.log, *others.values()]:
        if not p.is_file():
            ap.error(f"{p}: training log not found")
    plot_training_curve(a.log, a.out, title=a.title, others=others, label=a.label)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
