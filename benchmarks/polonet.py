"""POLoNet speed and numerics on CPU: fp32 vs bf16 autocast, and vs dense exact POLo.

* Decision time: input tensor build from the ScoringGrid + U-Net forward on 1x15x192x192 + goal
  pick (argmax of (e + beta x) exp(-lambda d) over the navigable cells), for fp32 and bf16 and each
  thread count. The peer in the same process is exact POLo (numba) at every navigable cell of the
  same grid.
* Training time per sample (forward + masked-L1/decision loss + backward + AdamW step, batch
  ``--batch``) for fp32 and bf16 autocast.
* Agreement: test MAE and decision regret of the same checkpoint evaluated in fp32 and in bf16 on
  ``--data-dir``'s test pairs (``runner=datagen`` output; skipped when absent), so a precision
  change that moved the decisions would show.

Uses the shipped checkpoint when present, else an untrained network of the default size (the
times do not depend on weights).

    python benchmarks/polonet.py [--repeats 10] [--threads 1 2] [--data-dir outputs/polonet_data_v3]

Last line: one JSON object (seconds; ratios as plain numbers; "cores": os.cpu_count()).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np
import torch


def _decision(scorer, grid, cand, cost, beta=5.0, lambda_=0.1):
    from polo.types import ScoringGrid

    # a new grid object per decision, as an agent makes: the scorer's same-grid reuse must not
    # turn repeats into cache hits
    grid = ScoringGrid(state=grid.state, prob=grid.prob, grid=grid.grid)
    scores = scorer.score(grid, cand, cost, beta, lambda_)
    return cand[int(np.argmax(scores))]


def _train_speed(ckpt: str, args) -> dict:
    """ms per training sample (fwd + loss + bwd + AdamW), fp32 vs bf16 autocast, all threads."""
    from polo.learning.checkpoint import load_checkpoint
    from polo.learning.precision import autocast
    from polo.learning.system import PoloNetSystem
    from polo.testing import system_kwargs

    torch.set_num_threads(max(args.threads))
    out = {}
    g = torch.Generator().manual_seed(0)
    b, s = args.batch, 192
    x = torch.rand(b, 15, s, s, generator=g) * 2 - 1
    y = torch.rand(b, 2, s, s, generator=g)
    m = torch.rand(b, s, s, generator=g) < 0.02
    c = torch.rand(b, s, s, generator=g) * 10
    for prec in ("fp32", "bf16"):
        net, meta = load_checkpoint(ckpt)
        system = PoloNetSystem(net=net.train(), model_kwargs=meta["model"],
                               label_scale=meta["label_scale"], **system_kwargs())
        opt = torch.optim.AdamW(system.parameters(), lr=1e-4)
        ts = []
        for i in range(args.train_steps + 1):
            t = time.perf_counter()
            with autocast(prec, "cpu"):
                loss = system._step((x, y, m, c), "train")
            opt.zero_grad()
            loss.backward()
            opt.step()
            if i:  # the first step warms up oneDNN
                ts.append(time.perf_counter() - t)
        out[f"train_ms_per_sample_{prec}"] = statistics.median(ts) / b * 1e3
        print(f"train {prec}: {out[f'train_ms_per_sample_{prec}']:.1f} ms/sample "
              f"(batch {b}, {max(args.threads)} threads)", flush=True)
    out["bf16_train_speedup"] = (out["train_ms_per_sample_fp32"]
                                 / out["train_ms_per_sample_bf16"])
    return out


def _agreement(ckpt: str, args) -> dict:
    """Test MAE and regret of one checkpoint in fp32 and bf16 on the same pairs."""
    import tempfile

    from polo.testing import make

    out = {}
    for prec in ("fp32", "bf16"):
        r = make("runner", ["runner=eval_polonet"], data_dir=args.data_dir,
                 output_dir=tempfile.mkdtemp(), checkpoints={"polonet": ckpt},
                 max_pairs=args.max_pairs, precision=prec, num_threads=max(args.threads)).run()
        row = r["rows"][0]
        out[f"test_mae_{prec}"] = row["mae"]
        for k, v in row["regret"].items():
            out[f"test_regret_median_{prec}_{k.split(',')[0]}"] = v["median"]
        out["agreement_pairs"] = r["pairs"]
        print(f"{prec}: test MAE {row['mae']:.4f}, median regret "
              + ", ".join(f"{k}: {v['median']:.3f}" for k, v in row["regret"].items()),
              flush=True)
    return out


def main() -> dict:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--exact-repeats", type=int, default=1)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--train-steps", type=int, default=4)
    ap.add_argument("--data-dir", default=None, help="datagen output with a test/ split")
    ap.add_argument("--max-pairs", type=int, default=200)
    ap.add_argument("--checkpoint", default=None, help="polonet-v1 file (default: the shipped)")
    args = ap.parse_args()
    from polo.learning.checkpoint import DEFAULT_CHECKPOINT, save_checkpoint
    from polo.learning.features import navigable_cells, path_cost_from_center
    from polo.learning.precision import bf16_supported
    from polo.testing import make
    from polo.testing.grids import synthetic_house_grid

    grid, _ = synthetic_house_grid(seed=3, size=192)
    cand = navigable_cells(grid)
    cost = path_cost_from_center(grid)[cand[:, 0], cand[:, 1]].astype(np.float64)
    cost = np.where(np.isfinite(cost), cost, 1e3)

    ckpt = args.checkpoint or DEFAULT_CHECKPOINT
    trained = os.path.exists(ckpt)
    if not trained:
        import tempfile

        net = make("model", ["+model=unet"])
        ckpt = os.path.join(tempfile.mkdtemp(), "untrained.pt")
        save_checkpoint(ckpt, net=net, model_kwargs=net.config, label_scale=[1.0, 1.0])

    res: dict = {"grid": [15, 192, 192], "candidates": int(len(cand)), "trained": trained,
                 "bf16_native": bf16_supported("cpu")}
    for prec in ("fp32", "bf16"):
        for th in args.threads:
            scorer = make("scorer", ["+scorer=polonet"], checkpoint=ckpt, num_threads=th,
                          precision=prec)
            for _ in range(2):
                _decision(scorer, grid, cand, cost)
            ts = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                _decision(scorer, grid, cand, cost)
                ts.append(time.perf_counter() - t)
            res[f"polonet_decision_s_{prec}_{th}t"] = statistics.median(ts)
            res[f"polonet_decision_min_s_{prec}_{th}t"] = min(ts)
            print(f"decision {prec} {th} thread(s): {statistics.median(ts) * 1e3:.1f} ms "
                  f"(min {min(ts) * 1e3:.1f})", flush=True)
    res["polonet_params"] = int(sum(p.numel() for p in scorer.net.parameters()))
    for th in args.threads:
        res[f"bf16_decision_speedup_{th}t"] = (res[f"polonet_decision_s_fp32_{th}t"]
                                               / res[f"polonet_decision_s_bf16_{th}t"])
    best = min(v for k, v in res.items() if k.startswith("polonet_decision_s_"))
    res["polonet_decision_s"] = best
    res.update(_train_speed(ckpt, args))
    if args.data_dir:
        res.update(_agreement(ckpt, args))

    exact = make("scorer", ["+scorer=polo"])
    exact.sums(grid, cand[:16])  # compile
    ts = []
    for _ in range(args.exact_repeats):
        t = time.perf_counter()
        _decision(exact, grid, cand, cost)
        ts.append(time.perf_counter() - t)
    res["exact_dense_decision_s"] = statistics.median(ts)
    res["speedup_vs_exact_dense"] = res["exact_dense_decision_s"] / best
    res["paper_polonet_s"] = 0.26
    res["target_s"] = 0.1
    res["torch_threads_default"] = torch.get_num_threads()
    res["load_avg_1m"] = os.getloadavg()[0]
    res["cores"] = os.cpu_count()
    return res


if __name__ == "__main__":
    out = main()
    print(json.dumps(out))
