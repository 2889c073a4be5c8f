"""POLoNet scaling evidence: test MAE and decision regret against epochs and train pairs.

Evaluates every ``epochs/epoch-NNN.pt`` / ``epochs/step-NNNNNN.pt`` of the given ``runner=train``
run directories (written by ``runner.export_epochs``, one per validation) on the test pairs with
``runner=eval_polonet``'s code, and plots

* left: median regret at beta 1 and 5 against optimizer steps (batch 8), one line style per run;
* right: the checkpoint each run selects (best validation regret) against its number of train
  pairs (runs made with ``data.train_pairs=N``), when the runs differ in it.

    python scripts/polonet_scaling.py --data-dir outputs/polonet_data_v3 \
        --runs outputs/train/v3_main outputs/train/v3_l1 --max-pairs 400 \
        --out docs/results/polonet/scaling [--merge]

Writes ``<out>.json`` (every figure, re-plottable with ``--replot``; ``--merge`` keeps the runs
already in it) and ``<out>.png``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path


def evaluate_runs(runs: list[str], data_dir: str, max_pairs: int | None, threads: int,
                  final_only: bool = False) -> dict:
    import torch

    from polo.learning.checkpoint import load_checkpoint
    from polo.provenance import display_path
    from polo.testing import make

    torch.set_num_threads(threads)
    out = {"data_dir": display_path(data_dir), "max_pairs": max_pairs, "runs": {}}
    for run in runs:
        files = (sorted((Path(run) / "epochs").glob("epoch-*.pt"))
                 + sorted((Path(run) / "epochs").glob("step-*.pt")))
        if final_only:  # only the checkpoint the run selected (its exported polonet.pt)
            files = [Path(run) / "polonet.pt"]
        if not files:
            raise SystemExit(f"{run}: no epochs/epoch-*.pt or step-*.pt (train with "
                             "runner.export_epochs=true)")
        final = Path(run) / "polonet.pt"
        _, meta = load_checkpoint(final if final.exists() else files[-1])
        info = meta.get("info", {})
        rows = []
        for f in files:
            r = make("runner", ["runner=eval_polonet"], data_dir=data_dir,
                     output_dir=tempfile.mkdtemp(), checkpoints={"polonet": str(f)},
                     max_pairs=max_pairs).run()
            row = r["rows"][0]
            _, m = load_checkpoint(f)
            inf, met = m.get("info", {}), m.get("metrics", {})
            rows.append({"epoch": int(inf.get("epoch", inf.get("epochs", 0))) + 1,
                         "global_step": int(inf.get("global_step", 0)),
                         "val_regret": met.get("val/regret_best", met.get("val/regret")),
                         "mae": row["mae"], "mae_exploit_cells": row["mae_on_exploitation_cells"],
                         "regret_median": {k.split(",")[0]: v["median"]
                                           for k, v in row["regret"].items()},
                         "regret_mean": {k.split(",")[0]: v["mean"]
                                         for k, v in row["regret"].items()},
                         "polo_r_median": {k.split(",")[0]: v["median"]
                                           for k, v in r["polo_r_regret"].items()},
                         "pairs": r["pairs"]})
            print(f"{run} epoch {rows[-1]['epoch']}: MAE {row['mae']:.4f} median regret "
                  f"{rows[-1]['regret_median']}", flush=True)
        out["runs"][display_path(run)] = {
            "train_pairs": info.get("train_pairs"), "rank_weight": info.get("rank_weight"),
            "exploit_weight": info.get("exploit_weight"), "augment": info.get("augment"),
            "init_checkpoint": info.get("init_checkpoint"),
            "skip": (meta.get("model") or {}).get("skip_connections", True), "epochs": rows}
    return out


def plot(res: dict, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    colors = {"beta=1": "tab:blue", "beta=3": "tab:orange", "beta=5": "tab:red"}
    styles = ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 1)), (0, (3, 1, 1, 1)), (0, (8, 2))]
    ax = axes[0]
    polo_r = None
    # training curves: runs evaluated at several checkpoints (single-checkpoint runs are the
    # data-size axis on the right)
    curves = {k: r for k, r in res["runs"].items() if len(r["epochs"]) > 1}
    for (name, run), ls in zip(curves.items(), styles, strict=False):
        steps = [r["global_step"] for r in run["epochs"]]
        for b in ("beta=1", "beta=5"):
            ax.plot(steps, [r["regret_median"].get(b) for r in run["epochs"]], linestyle=ls,
                    color=colors[b], marker="o", ms=3, label=f"{Path(name).name} {b}")
        polo_r = run["epochs"][0]["polo_r_median"]
    if polo_r:
        for b in ("beta=1", "beta=5"):
            ax.axhline(polo_r[b], color=colors[b], lw=0.8, alpha=0.6)
    ax.axhline(0.15, color="k", lw=0.8, ls=":", label="target (beta=5) 0.15")
    ax.set_xlabel("optimizer steps (batch 8; one epoch of the 10,370 pairs = 1,297 steps)")
    ax.set_ylabel("median decision regret (test pairs)")
    ax.set_yscale("log")
    ax.set_title("regret vs training (thin lines: POLo-R, exact on 150 cells)")
    ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    ax = axes[1]
    # the data-size axis: runs from scratch with the full model and augmentation, same budget
    # (runs recorded before these fields existed are not on this axis)
    axis = [run for run in res["runs"].values() if run["train_pairs"]
            and "init_checkpoint" in run and not run["init_checkpoint"] and run.get("skip", True)
            and run.get("augment", True) is not False]
    # one training budget on this axis (the one most runs share), so that only the data varies
    budgets = [max(r["global_step"] for r in run["epochs"]) for run in axis]
    common = None
    if budgets:
        common = max(set(budgets), key=budgets.count)
        axis = [run for run, b in zip(axis, budgets, strict=True) if b == common]
    pts = sorted(((run["train_pairs"], min(run["epochs"], key=lambda r: r["val_regret"]
                                           if r["val_regret"] is not None else r["mae"]))
                  for run in axis), key=lambda t: t[0])
    if len({n for n, _ in pts}) > 1:
        for b, c in colors.items():
            ax.plot([n for n, _ in pts], [r["regret_median"][b] for _, r in pts], "-o", color=c,
                    label=f"median regret {b}")
        ax2 = ax.twinx()
        ax2.plot([n for n, _ in pts], [r["mae"] for _, r in pts], "-s", color="gray",
                 label="MAE")
        ax2.set_ylabel("test MAE (normalised)")
        ax.set_xscale("log")
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "one train-set size so far\n(runs with data.train_pairs=N go here)",
                ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("train pairs")
    steps = f"{common:,} steps each" if common else "same steps"
    ax.set_title(f"selected checkpoint (best val regret) vs train pairs\n(from scratch, {steps})")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data-dir", default="outputs/polonet_data_v3")
    ap.add_argument("--runs", nargs="+", default=[])
    ap.add_argument("--max-pairs", type=int, default=400)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default="docs/results/polonet/scaling")
    ap.add_argument("--replot", action="store_true", help="only redraw <out>.png from <out>.json")
    ap.add_argument("--final-only", action="store_true",
                    help="evaluate only each run's selected checkpoint (polonet.pt), not every "
                         "validation's export")
    ap.add_argument("--merge", action="store_true",
                    help="keep the runs already in <out>.json (re-evaluating only --runs)")
    args = ap.parse_args()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if args.replot:
        res = json.loads(out.with_suffix(".json").read_text())
    else:
        if not args.runs:
            raise SystemExit("--runs: give at least one runner=train run directory")
        res = evaluate_runs(args.runs, args.data_dir, args.max_pairs, args.threads,
                            final_only=args.final_only)
        if args.merge and out.with_suffix(".json").exists():
            old = json.loads(out.with_suffix(".json").read_text())
            res["runs"] = {**old.get("runs", {}), **res["runs"]}
        out.with_suffix(".json").write_text(json.dumps(res, indent=1) + "\n")
    plot(res, out.with_suffix(".png"))
    print(f"wrote {out.with_suffix('.png')} and {out.with_suffix('.json')}")


if __name__ == "__main__":
    main()
