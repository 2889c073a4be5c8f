"""POLoNet's decisions measured on labelled pairs (``runner=eval_polonet``), in NumPy: the regret
of the goal a predicted score map picks (per pair and over a split), the exact POLo decisions'
sensitivity to beta, and the navigable cells of a stored input. The training loss's batched torch
form of the same regret is :func:`polo.learning.system.decision_terms`."""

from __future__ import annotations

import numpy as np


def beta_sensitivity(labels: np.ndarray, masks: np.ndarray, cost: np.ndarray,
                     betas: list[float], lambdas: list[float]) -> dict:
    """Exact POLo decisions across betas: per ``beta=b,lambda=l`` (b after the first beta) the
    share of pairs whose exact argmax differs from the first beta's (over all pairs, and over the
    pairs with any exploitation, the only ones where beta can matter), the regret of keeping the
    first beta's goal under b, and the exploitation share ``b x / (e + b x)`` of the score at the
    exact goal under b (mean over the pairs with exploitation)."""
    out = {}
    for lam in lambdas:
        for beta in betas[1:]:
            flips, regs, has, share = [], [], [], []
            for i, sel in _decidable(masks, cost):
                e, x, d = labels[i, 0][sel], labels[i, 1][sel], cost[i][sel]
                decay = np.exp(-lam * d)
                best = int(np.argmax((e + beta * x) * decay))
                flips.append(best != int(np.argmax((e + betas[0] * x) * decay)))
                has.append(bool((x > 0).any()))
                tot = e[best] + beta * x[best]
                share.append(float(beta * x[best] / tot) if tot > 0 else 0.0)
                # the first beta's exact goal as the "prediction"
                regs.append(regret(e, x, e + betas[0] * x, np.zeros_like(x), d, beta, lam))
            v = np.asarray(regs, dtype=float)
            f, h, sh = (np.asarray(a) for a in (flips, has, share))
            out[f"beta={beta:g},lambda={lam:g}"] = {
                "changed": float(f.mean()) if f.size else None,
                "regret": float(np.nanmean(v)) if v.size else None, "pairs": int(f.size),
                "pairs_with_exploitation": int(h.sum()),
                "changed_given_exploitation": float(f[h].mean()) if h.any() else None,
                "exploit_share_given_exploitation": float(sh[h].mean()) if h.any() else None}
    return out


def regret_stats(exact: np.ndarray, pred: np.ndarray, masks: np.ndarray, cost: np.ndarray,
                 betas: list[float], lambdas: list[float]) -> dict:
    """Per ``beta=b,lambda=l``: the mean, median and top-1 share (regret 0) of :func:`regret` of
    the predicted sums ``pred`` against the exact ``exact`` (both ``[n, 2, Y, X]``) over the
    pairs with two or more labelled reachable cells, and how many pairs count."""
    out = {}
    for lam in lambdas:
        for beta in betas:
            vals = []
            for i, sel in _decidable(masks, cost):
                vals.append(regret(exact[i, 0][sel], exact[i, 1][sel], pred[i, 0][sel],
                                   pred[i, 1][sel], cost[i][sel], beta, lam))
            v = np.asarray(vals, dtype=float)
            v = v[np.isfinite(v)]
            out[f"beta={beta:g},lambda={lam:g}"] = {
                "mean": float(v.mean()) if v.size else None,
                "median": float(np.median(v)) if v.size else None,
                "top1": float((v == 0).mean()) if v.size else None, "pairs": int(v.size)}
    return out


def _decidable(masks: np.ndarray, cost: np.ndarray):
    """(pair index, its labelled reachable cells) of the pairs with a choice (two such cells)."""
    for i in range(len(masks)):
        sel = masks[i] & np.isfinite(cost[i])
        if sel.sum() >= 2:
            yield i, sel


def regret(explore: np.ndarray, exploit: np.ndarray, pred_e: np.ndarray, pred_x: np.ndarray,
           path_cost: np.ndarray, beta: float, lambda_: float) -> float:
    """Relative regret of picking argmax of the predicted score instead of the exact one."""
    decay = np.exp(-lambda_ * path_cost)
    exact = (explore + beta * exploit) * decay
    best = float(exact.max())
    if not best > 0:
        return float("nan")
    pick = int(np.argmax((pred_e + beta * pred_x) * decay))
    return (best - float(exact[pick])) / best


def navigable_from_input(x: np.ndarray) -> np.ndarray:
    """bool ``[Y, X]``: the navigable cells of a POLoNet input (layer 1, 0.1 m, known free and
    no occupied voxel above it; occupied voxels carry p > 0, free 0, unknown -1), as
    :func:`polo.learning.features.navigable_mask` computes them from the grid."""
    x = np.asarray(x, dtype=np.float32)
    return (x[1] == 0) & ~(x[1:] > 0).any(axis=0)
