"""POLoNet checkpoints measured on the labelled pairs of a split (``runner=eval_polonet``, the
paper's Table I): test-set MAE per row, decision regret, the POLo-R and random-pick references,
the exact labels' beta sensitivity; and the ``polonet_eval.md`` / ``metrics.json`` made of them.

* MAE: mean |prediction - exact| over the labelled cells, per channel and both, in *normalised
  label units* (labels divided by the per-channel ``label_scale`` of the first row's checkpoint,
  so every row is measured on the same scale).
* Decision regret (:func:`polo.learning.decisions.regret_stats`) for each beta and lambda, on the
  raw sums: ``(e + beta x)`` mixes the channels at their true scale.
"""

from __future__ import annotations

import numpy as np
import torch

from polo.errors import PoloError
from polo.learning.checkpoint import load_checkpoint
from polo.learning.decisions import beta_sensitivity, navigable_from_input, regret_stats
from polo.learning.precision import autocast
from polo.provenance import display_path


def predict(net, inputs, idx: np.ndarray, *, batch_size: int, device: str,
            precision: str) -> np.ndarray:
    """Normalised predictions [n, 2, S, S] (float32) of ``net`` on the pairs ``idx`` of the
    stored ``inputs``, ``batch_size`` pairs per forward pass."""
    outs = []
    dev = torch.device(device).type
    with torch.inference_mode(), autocast(precision, dev):
        for s in range(0, len(idx), batch_size):
            x = torch.as_tensor(np.asarray(inputs[idx[s:s + batch_size]], dtype=np.float32),
                                device=device)
            outs.append(net(x).float().clamp_min(0).cpu().numpy())
    return np.concatenate(outs)


def evaluate_pairs(arrays, idx: np.ndarray, *, checkpoints: dict[str, str | None],
                   paper_rows: dict[str, tuple[str, float | None]], betas: list[float],
                   lambdas: list[float], batch_size: int, device: str, precision: str,
                   sample_candidates: int, seed: int) -> dict:
    """The evaluation of ``checkpoints`` (row key -> polonet-v1 file, null: not configured) on
    the pairs ``idx`` of a split's ``arrays`` (:func:`polo.learning.data.open_split`): one row
    each (``paper_rows``: key -> (row name, paper MAE)), the references and the beta
    sensitivity. A row whose file fails to load is reported as such, except the first."""
    labels = np.asarray(arrays["labels"][idx], dtype=np.float32)
    masks = np.asarray(arrays["masks"][idx])
    cost = np.asarray(arrays["path_cost"][idx], dtype=np.float32)
    rows, scale = [], None
    rng = np.random.default_rng(seed)
    for key, path in checkpoints.items():
        name, paper = paper_rows.get(key, (key, None))
        if not path:
            rows.append({"model": name, "status": "no checkpoint configured"})
            continue
        try:
            net, meta = load_checkpoint(path, device=device)
        except PoloError as exc:
            if key == next(iter(checkpoints)):
                raise
            rows.append({"model": name, "status": str(exc)})
            continue
        if scale is None:
            scale = np.asarray(meta["label_scale"], dtype=np.float32)
        own = np.asarray(meta["label_scale"], dtype=np.float32).reshape(1, 2, 1, 1)
        # predictions in sums, then in the common normalised units
        pred = predict(net, arrays["inputs"], idx, batch_size=batch_size, device=device,
                       precision=precision) * own / scale.reshape(1, 2, 1, 1)
        row = {"model": name, "checkpoint": display_path(path), "status": "ok",
               **_mae(pred, labels / scale.reshape(1, 2, 1, 1), labels, masks),
               "paper_mae": paper, "train_pairs": meta.get("info", {}).get("train_pairs"),
               "regret": {}}
        # the decision uses raw sums: (e + beta x) mixes the channels at their true scale
        row["regret"] = regret_stats(labels, pred * scale.reshape(1, 2, 1, 1), masks, cost,
                                     betas, lambdas)
        rows.append(row)
    rand = regret_stats(labels, rng.random(labels.shape).astype(np.float32), masks, cost,
                        betas, lambdas)
    sampled, polo_r_k = _polo_r_sample(arrays["inputs"], idx, masks, cost, sample_candidates,
                                       rng)
    polo_r = regret_stats(labels, np.where(sampled[:, None], labels, -1.0), masks, cost, betas,
                          lambdas)
    return {"pairs": int(len(idx)), "label_scale": None if scale is None else scale.tolist(),
            "rows": rows, "random_pick_regret": rand, "polo_r_regret": polo_r,
            "sample_candidates": sample_candidates, "precision": precision,
            "polo_r_labelled_draws_per_pair": float(np.mean(polo_r_k)) if polo_r_k else None,
            "labelled_cells_per_pair": float(masks.sum((1, 2)).mean()),
            "exact_beta_sensitivity": beta_sensitivity(labels, masks, cost, betas, lambdas)}


def _mae(pred: np.ndarray, norm: np.ndarray, labels: np.ndarray, masks: np.ndarray) -> dict:
    """A row's MAE fields: both channels (mean, std), each channel, on the cells that see
    something promising, and how many of those."""
    err = np.abs(pred - norm)
    m = np.broadcast_to(masks[:, None], err.shape)
    e_c = [float(err[:, c][masks].mean()) for c in range(2)]
    has_x = masks & (labels[:, 1] > 0)  # labelled cells that see something promising
    return {"mae": float(err[m].mean()), "mae_std": float(err[m].std()),
            "mae_explore": e_c[0], "mae_exploit": e_c[1],
            "mae_on_exploitation_cells": float(err.transpose(1, 0, 2, 3)[:, has_x].mean())
            if has_x.any() else None,
            "exploitation_cells": int(has_x.sum())}


def _polo_r_sample(inputs, idx: np.ndarray, masks: np.ndarray, cost: np.ndarray,
                   sample_candidates: int, rng: np.random.Generator
                   ) -> tuple[np.ndarray, list[int]]:
    """POLo-R's candidates per pair (bool [n, Y, X]) and how many labelled cells each drew.

    POLo-R scores ``sample_candidates`` cells drawn uniformly from *all* navigable cells of the
    crop. Only the labelled cells (themselves a uniform draw) have exact scores, so POLo-R's
    sample is emulated by the same share of the labelled ones:
    k = sample_candidates x labelled / navigable."""
    sampled = np.zeros(masks.shape, bool)
    polo_r_k = []
    for i in range(len(masks)):
        cells = np.flatnonzero(masks[i] & np.isfinite(cost[i]))
        if len(cells):
            nav = max(int(navigable_from_input(inputs[idx[i]]).sum()), int(masks[i].sum()))
            k = sample_candidates * masks[i].sum() / max(nav, 1)
            k = int(min(len(cells), max(1, round(k))))
            polo_r_k.append(k)
            sampled.flat[i * masks[i].size + rng.choice(cells, size=k, replace=False)] = True
    return sampled, polo_r_k


def summary_metrics(result: dict, paper_rows: dict[str, tuple[str, float | None]]) -> dict:
    """The compact summary (``metrics.json``): pair counts, MAE per row, median regret per
    row and beta (first lambda), for the POLoNet rows and the POLo-R reference."""
    lam = result["lambdas"][0]
    keys = {f"{b:g}": f"beta={b:g},lambda={lam:g}" for b in result["betas"]}
    ok = [r for r in result["rows"] if r.get("status") == "ok"]
    row_key = {v[0]: k for k, v in paper_rows.items()}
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


def _fmt(v, p=4):
    return "-" if v is None else f"{v:.{p}f}"


def _regret_cells(rr: dict, keys: list[str]) -> str:
    """``median / mean (top-1 share)`` per regret key, as table cells."""
    return " | ".join(f"{_fmt(rr[k]['median'], 3)} / {_fmt(rr[k]['mean'], 3)} "
                      f"({_fmt(rr[k]['top1'], 2)})" for k in keys)


def markdown(result: dict) -> str:
    """``polonet_eval.md``: the rows' MAE and regret, the references, the beta sensitivity."""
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
    for r in result["rows"]:
        if r.get("status") != "ok":
            lines.append(f"| {r['model']} | {r['status']} |" + " |" * (4 + len(keys)))
            continue
        lines.append(f"| {r['model']} | {r['mae']:.4f} +- {r['mae_std']:.4f} | "
                     f"{r['mae_explore']:.4f} | {r['mae_exploit']:.4f} | "
                     f"{_fmt(r['paper_mae'])} | {_regret_cells(r['regret'], keys)} |")
    for label, rr in ((f"exact POLo on {result.get('sample_candidates', 150)} random "
                       "cells (POLo-R, reference)", result.get("polo_r_regret")),
                      ("random pick (reference)", result["random_pick_regret"])):
        if rr:
            lines.append(f"| {label} | - | - | - | - | {_regret_cells(rr, keys)} |")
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
            lines.append(f"| {k} | {_fmt(v['changed'], 2)} ({v['pairs']} pairs) | "
                         f"{_fmt(v['regret'], 3)} | {v['pairs_with_exploitation']} | "
                         f"{_fmt(v['changed_given_exploitation'], 2)} | "
                         f"{_fmt(v['exploit_share_given_exploitation'], 2)} |")
    return "\n".join(lines) + "\n"
