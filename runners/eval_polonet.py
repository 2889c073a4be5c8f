"""``runner=eval_polonet``: POLoNet test-set MAE (the paper's ablation table) and decision regret.

Rows: one per checkpoint in ``checkpoints`` (keys ``polonet``, ``wo_skip``, ``wo_augment`` are
the paper's rows POLoNet, w/o skip connections, w/o data augmentation; other keys are shown as
they are). Rows whose checkpoint is null or missing are reported as such, except the first.

* MAE: mean |prediction - exact| over the labelled cells of the test pairs, per channel and both,
  in *normalised label units* (labels divided by the per-channel ``label_scale`` of the first
  row's checkpoint, so every row is measured on the same scale). The paper's numbers (0.0117,
  0.0258, 0.0190) are on the paper's own scale, so compare ratios between rows, not values.
* Decision regret for each beta in ``betas`` and lambda in ``lambdas``: over the labelled cells
  reachable from the robot, the exact score is ``(e + beta x) exp(-lambda d)`` with ``d`` the
  geodesic path cost stored in the pair; regret = (exact max - exact score at POLoNet's argmax) /
  exact max, averaged over test pairs (0 = POLoNet picks the exact POLo goal). A uniformly random
  pick is reported as a reference row.
* Beta sensitivity of the exact labels (no model involved): for each beta after the first, the
  share of test pairs whose exact argmax differs from the exact argmax at the first beta, and the
  regret of keeping that first-beta goal, also among the pairs with any exploitation (beta can
  only matter there). Near 0 means beta does not change POLo's decisions on this data (the
  exploitation sum is too small beside the exploration sum), whatever the model.

Writes ``polonet_eval.md`` and ``polonet_eval.json`` into the run directory.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import torch

from polo.errors import ConfigError, DataFileError, PoloError, check_range
from polo.learning.checkpoint import load_checkpoint
from polo.learning.data import open_split
from polo.learning.decisions import beta_sensitivity, navigable_from_input, regret
from polo.learning.precision import autocast
from polo.learning.precision import resolve as resolve_precision
from polo.provenance import code_version, display_path, strip_cwd

log = logging.getLogger(__name__)

# the keys of the paper mapping (conf/table/polonet_ablation.yaml) the runner reads
PAPER_KEYS = ("rows",)


class EvalPolonetRunner:
    """Evaluate POLoNet checkpoints on the test pairs of ``data_dir/<split>``.

    Args:
        data_dir: datagen output directory.
        checkpoints: row name -> polonet-v1 checkpoint path (null: row skipped).
        output_dir: run directory for the tables.
        split: which split to evaluate (test).
        betas, lambdas: decision-regret grid.
        batch_size: pairs per forward pass.
        max_pairs: evaluate at most this many pairs (None: all).
        device, num_threads: torch settings.
        precision: ``auto`` / ``bf16`` / ``fp32`` (:mod:`polo.learning.precision`).
        sample_candidates: the reference row "POLo-R": exact POLo on this many labelled cells
            drawn uniformly per pair (its decision's regret against the best labelled cell).
        metrics_path: also write the summary ``metrics.json`` here (test/train pair counts, MAE
            and median regret per row; e.g. ``docs/results/polonet/metrics.json``).
    """

    def __init__(self, *, data_dir: str, output_dir: str, checkpoints: dict[str, str | None],
                 split: str, betas: list[float], lambdas: list[float], batch_size: int,
                 max_pairs: int | None, device: str, num_threads: int | None, precision: str,
                 sample_candidates: int, metrics_path: str | None, seed: int, paper: dict,
                 config: dict | None = None):
        checkpoints = dict(checkpoints or {})
        rows = dict((paper or {}).get("rows") or {})
        if any(not isinstance(r, dict) or "name" not in r for r in rows.values()):
            raise ConfigError("runner.paper.rows", "each row needs a name (and the paper's mae)")
        # config key -> (row name, paper MAE)
        self.paper_rows = {k: (str(r["name"]), r.get("mae")) for k, r in rows.items()}
        if not any(checkpoints.values()):
            raise ConfigError("runner.checkpoints", "no row has a checkpoint")
        for b in betas:
            check_range("runner.betas", b, 0)
        for lam in lambdas:
            check_range("runner.lambdas", lam, 0)
        check_range("runner.batch_size", batch_size, 1)
        if max_pairs is not None:
            check_range("runner.max_pairs", max_pairs, 1)
        self.data_dir, self.output_dir = Path(data_dir), Path(output_dir)
        self.checkpoints, self.split = checkpoints, split
        self.betas, self.lambdas = [float(b) for b in betas], [float(v) for v in lambdas]
        self.batch_size, self.max_pairs = int(batch_size), max_pairs
        check_range("runner.sample_candidates", sample_candidates, 1)
        self.device, self.num_threads, self.seed = device, num_threads, seed
        self.precision = resolve_precision(precision, torch.device(device).type,
                                           key="runner.precision")
        self.sample_candidates = int(sample_candidates)
        self.metrics_path = metrics_path
        self.config = config or {}

    def _predict(self, net, arrays, idx: np.ndarray) -> np.ndarray:
        """Normalised predictions [n, 2, S, S] (float32) of ``net`` on pairs ``idx``."""
        outs = []
        dev = torch.device(self.device).type
        with torch.inference_mode(), autocast(self.precision, dev):
            for s in range(0, len(idx), self.batch_size):
                x = torch.as_tensor(np.asarray(arrays["inputs"][idx[s:s + self.batch_size]],
                                               dtype=np.float32), device=self.device)
                outs.append(net(x).float().clamp_min(0).cpu().numpy())
        return np.concatenate(outs)

    def run(self) -> dict:
        if self.num_threads is not None:
            torch.set_num_threads(int(self.num_threads))
        split_dir = self.data_dir / self.split
        if not split_dir.is_dir():
            raise DataFileError(f"{split_dir}: no {self.split} pairs; make them with python "
                                "run.py runner=datagen")
        arrays = open_split(split_dir)
        n = len(arrays["inputs"])
        idx = np.arange(n if self.max_pairs is None else min(n, self.max_pairs))
        labels = np.asarray(arrays["labels"][idx], dtype=np.float32)
        masks = np.asarray(arrays["masks"][idx])
        cost = np.asarray(arrays["path_cost"][idx], dtype=np.float32)
        rows, scale = [], None
        rng = np.random.default_rng(self.seed)
        t0 = time.time()
        for key, path in self.checkpoints.items():
            name, paper = self.paper_rows.get(key, (key, None))
            if not path:
                rows.append({"model": name, "status": "no checkpoint configured"})
                continue
            try:
                net, meta = load_checkpoint(path, device=self.device)
            except PoloError as exc:
                if key == next(iter(self.checkpoints)):
                    raise
                rows.append({"model": name, "status": str(exc)})
                continue
            if scale is None:
                scale = np.asarray(meta["label_scale"], dtype=np.float32)
            own = np.asarray(meta["label_scale"], dtype=np.float32).reshape(1, 2, 1, 1)
            # predictions in sums, then in the common normalised units
            pred = self._predict(net, arrays, idx) * own / scale.reshape(1, 2, 1, 1)
            norm = labels / scale.reshape(1, 2, 1, 1)
            err = np.abs(pred - norm)
            m = np.broadcast_to(masks[:, None], err.shape)
            e_c = [float(err[:, c][masks].mean()) for c in range(2)]
            has_x = masks & (labels[:, 1] > 0)  # labelled cells that see something promising
            row = {"model": name, "checkpoint": display_path(path), "status": "ok",
                   "mae": float(err[m].mean()), "mae_std": float(err[m].std()),
                   "mae_explore": e_c[0], "mae_exploit": e_c[1],
                   "mae_on_exploitation_cells": float(err.transpose(1, 0, 2, 3)[:, has_x]
                                                      .mean()) if has_x.any() else None,
                   "exploitation_cells": int(has_x.sum()),
                   "paper_mae": paper, "train_pairs": meta.get("info", {}).get("train_pairs"),
                   "regret": {}}
            # the decision uses raw sums: (e + beta x) mixes the channels at their true scale
            row["regret"] = self._regrets(labels, pred * scale.reshape(1, 2, 1, 1), masks, cost)
            rows.append(row)
        rand = self._regrets(labels, rng.random(labels.shape).astype(np.float32), masks, cost)
        # POLo-R's decision: exact scores on sample_candidates cells drawn uniformly from *all*
        # navigable cells of the crop. Only the labelled cells (themselves a uniform draw) have
        # exact scores, so POLo-R's sample is emulated by the same share of the labelled ones:
        # k = sample_candidates x labelled / navigable.
        sampled = np.zeros(labels.shape[:1] + labels.shape[2:], bool)
        polo_r_k = []
        for i in range(len(labels)):
            cells = np.flatnonzero(masks[i] & np.isfinite(cost[i]))
            if len(cells):
                nav = max(int(navigable_from_input(arrays["inputs"][idx[i]]).sum()),
                          int(masks[i].sum()))
                k = self.sample_candidates * masks[i].sum() / max(nav, 1)
                k = int(min(len(cells), max(1, round(k))))
                polo_r_k.append(k)
                sampled.flat[i * masks[i].size + rng.choice(cells, size=k, replace=False)] = True
        polo_r = self._regrets(labels, np.where(sampled[:, None], labels, -1.0), masks, cost)
        sens = beta_sensitivity(labels, masks, cost, self.betas, self.lambdas)
        result = {"split": self.split, "pairs": int(len(idx)), "label_scale":
                  None if scale is None else scale.tolist(), "rows": rows,
                  "random_pick_regret": rand, "polo_r_regret": polo_r,
                  "sample_candidates": self.sample_candidates, "precision": self.precision,
                  "polo_r_labelled_draws_per_pair": float(np.mean(polo_r_k)) if polo_r_k
                  else None,
                  "labelled_cells_per_pair": float(masks.sum((1, 2)).mean()),
                  "exact_beta_sensitivity": sens,
                  "betas": self.betas, "lambdas": self.lambdas,
                  "seconds": round(time.time() - t0, 1), "code_version": code_version(),
                  "config": strip_cwd(self.config)}
        self.output_dir.mkdir(parents=True, exist_ok=True)
        (self.output_dir / "polonet_eval.json").write_text(json.dumps(result, indent=1))
        (self.output_dir / "polonet_eval.md").write_text(self.markdown(result))
        metrics = self.summary_metrics(result)
        (self.output_dir / "metrics.json").write_text(json.dumps(metrics, indent=1))
        if self.metrics_path:
            Path(self.metrics_path).parent.mkdir(parents=True, exist_ok=True)
            Path(self.metrics_path).write_text(json.dumps(metrics, indent=1) + "\n")
        log.info("\n%s", self.markdown(result))
        return result

    def _regrets(self, exact: np.ndarray, pred: np.ndarray, masks: np.ndarray,
                 cost: np.ndarray) -> dict:
        out = {}
        for lam in self.lambdas:
            for beta in self.betas:
                vals = []
                for i in range(len(exact)):
                    sel = masks[i] & np.isfinite(cost[i])
                    if sel.sum() < 2:
                        continue
                    vals.append(regret(exact[i, 0][sel], exact[i, 1][sel], pred[i, 0][sel],
                                       pred[i, 1][sel], cost[i][sel], beta, lam))
                v = np.asarray(vals, dtype=float)
                v = v[np.isfinite(v)]
                out[f"beta={beta:g},lambda={lam:g}"] = {
                    "mean": float(v.mean()) if v.size else None,
                    "median": float(np.median(v)) if v.size else None,
                    "top1": float((v == 0).mean()) if v.size else None, "pairs": int(v.size)}
        return out

    def summary_metrics(self, result: dict) -> dict:
        """The compact summary (``metrics.json``): pair counts, MAE per row, median regret per
        row and beta (first lambda), for the POLoNet rows and the POLo-R reference."""
        lam = result["lambdas"][0]
        keys = {f"{b:g}": f"beta={b:g},lambda={lam:g}" for b in result["betas"]}
        ok = [r for r in result["rows"] if r.get("status") == "ok"]
        row_key = {v[0]: k for k, v in self.paper_rows.items()}
        out = {"test_pairs": result["pairs"],
               "train_pairs": next((r["train_pairs"] for r in ok if r.get("train_pairs")), None),
               "labelled_cells_per_pair": round(result["labelled_cells_per_pair"], 1),
               "lambda": lam, "precision": result["precision"],
               "mae": {row_key.get(r["model"], r["model"]): r["mae"] for r in ok},
               "mae_on_exploitation_cells": {row_key.get(r["model"], r["model"]):
                                             r["mae_on_exploitation_cells"] for r in ok},
               "regret_median": {}, "regret_mean": {}}
        named = [(row_key.get(r["model"], r["model"]), r["regret"]) for r in ok]
        named += [(f"polo_r_{result['sample_candidates']}", result["polo_r_regret"]),
                  ("random", result["random_pick_regret"])]
        for name, reg in named:
            out["regret_median"][name] = {b: reg[k]["median"] for b, k in keys.items()}
            out["regret_mean"][name] = {b: reg[k]["mean"] for b, k in keys.items()}
        out["code_version"] = result["code_version"]
        return out

    @staticmethod
    def markdown(result: dict) -> str:
        keys = [f"beta={b:g},lambda={lam:g}" for lam in result["lambdas"] for b in result["betas"]]
        lines = [f"# POLoNet evaluation ({result['split']} split, {result['pairs']} pairs)", "",
                 "MAE over labelled cells in normalised label units (labels / label_scale "
                 f"{result['label_scale']}; the paper's numbers use its own scale: compare "
                 "ratios between rows). Regret = (exact max - exact score at the model's "
                 "argmax) / exact max over a pair's labelled reachable cells: median / mean over "
                 "pairs; in parentheses: share of pairs where the model picks the exact "
                 "argmax.", "",
                 "| model | MAE (both) | MAE explore | MAE exploit | paper MAE | "
                 + " | ".join(f"regret {k}" for k in keys) + " |",
                 "|" + " --- |" * (5 + len(keys))]

        def fmt(v, p=4):
            return "-" if v is None else f"{v:.{p}f}"

        for r in result["rows"]:
            if r.get("status") != "ok":
                lines.append(f"| {r['model']} | {r['status']} |" + " |" * (4 + len(keys)))
                continue
            regs = " | ".join(f"{fmt(r['regret'][k]['median'], 3)} / "
                              f"{fmt(r['regret'][k]['mean'], 3)} "
                              f"({fmt(r['regret'][k]['top1'], 2)})" for k in keys)
            lines.append(f"| {r['model']} | {r['mae']:.4f} +- {r['mae_std']:.4f} | "
                         f"{r['mae_explore']:.4f} | {r['mae_exploit']:.4f} | "
                         f"{fmt(r['paper_mae'])} | {regs} |")
        for label, rr in ((f"exact POLo on {result.get('sample_candidates', 150)} random "
                           "cells (POLo-R, reference)", result.get("polo_r_regret")),
                          ("random pick (reference)", result["random_pick_regret"])):
            if rr:
                lines.append(f"| {label} | - | - | - | - | "
                             + " | ".join(f"{fmt(rr[k]['median'], 3)} / "
                                          f"{fmt(rr[k]['mean'], 3)} ({fmt(rr[k]['top1'], 2)})"
                                          for k in keys) + " |")
        sens = result.get("exact_beta_sensitivity") or {}
        if sens:
            b0 = result["betas"][0]
            lines += ["", f"Does beta change the exact POLo decision? (vs beta={b0:g}, exact "
                      "labels, no model)", "",
                      "| beta, lambda | pairs whose exact goal changes | regret of the "
                      f"beta={b0:g} goal | pairs with exploitation | goal changes among them | "
                      "exploitation share of the score at the goal, among them |",
                      "| --- | --- | --- | --- | --- | --- |"]
            for k, v in sens.items():
                lines.append(f"| {k} | {fmt(v['changed'], 2)} ({v['pairs']} pairs) | "
                             f"{fmt(v['regret'], 3)} | {v['pairs_with_exploitation']} | "
                             f"{fmt(v['changed_given_exploitation'], 2)} | "
                             f"{fmt(v['exploit_share_given_exploitation'], 2)} |")
        return "\n".join(lines) + "\n"
