"""The POLoNet training system (LightningModule); the network itself is :class:`PoloUNet`.

Loss, in normalised label units:

* masked L1 on the labelled cells, the exploitation channel weighted ``exploit_weight`` times
  (the authors scaled that target x5): L1 rather than L2 because the POLo sums are heavy-tailed
  (a cell next to a high-probability voxel has a huge p/d term); it is also the paper's loss and
  the metric we report (MAE);
* plus ``rank_weight`` x a listwise *decision* loss: what an agent does with the two channels is
  ``argmax (e + beta x) exp(-lambda d)`` over its candidates, so for each beta in ``betas`` the
  predicted and exact scores of a pair's labelled, reachable cells (``d`` = the pair's stored path
  cost) are divided by the exact maximum and compared as softmax distributions at temperature
  ``tau`` (KL divergence; ListNet). A small ``tau`` concentrates it on the cells within a few
  percent of the best, which is where the decision regret is made.

Validation logs MAE and the decision regret ``(max exact - exact at the predicted argmax) / max
exact`` per beta; checkpoints are selected by the mean regret over ``betas`` (``val/regret``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import lightning as L
import torch
from torch import nn

from polo.errors import ConfigError, build_params, check_range


@dataclass(frozen=True)
class LossParams:
    """The training loss and the validation regret (``runner=train`` sets every field).

    Args:
        exploit_weight: L1 weight of the exploitation channel (the exploration channel's is 1).
        rank_weight: weight of the listwise decision loss (0 = L1 only).
        betas, lambda_, tau: the decision loss's and validation regret's betas, path-cost decay
            (1/m, as ``agent.lambda_``) and softmax temperature (relative score units).
    """

    exploit_weight: float
    rank_weight: float
    betas: list[float]
    lambda_: float
    tau: float

    def __post_init__(self) -> None:
        k = "runner."
        check_range(k + "exploit_weight", self.exploit_weight, 0)
        check_range(k + "rank_weight", self.rank_weight, 0)
        check_range(k + "lambda_", self.lambda_, 0)
        check_range(k + "tau", self.tau, 0, lo_open=True)
        betas = [float(b) for b in self.betas]
        if not betas:
            raise ConfigError(k + "betas", "need at least one beta")
        for b in betas:
            check_range(k + "betas", b, 0)
        for name in ("exploit_weight", "rank_weight", "lambda_", "tau"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "betas", betas)


def masked_l1(pred: torch.Tensor, label: torch.Tensor, mask: torch.Tensor
              ) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean |pred - label| over labelled cells: (both channels, per channel [C])."""
    m = mask.unsqueeze(1).to(pred.dtype)  # [B,1,H,W]
    n = m.sum().clamp_min(1.0)
    err = (pred - label).abs() * m
    per_channel = err.sum(dim=(0, 2, 3)) / n
    return per_channel.mean(), per_channel


def combined_scores(y: torch.Tensor, decay: torch.Tensor, weight: float) -> torch.Tensor:
    """``(e + weight x) * decay`` per cell, the batched torch form of
    :func:`polo.scoring.polo.combine_sums`: ``y`` [B,2,H,W], ``decay`` [B,H,W] -> [B,H,W]."""
    return (y[:, 0] + weight * y[:, 1]) * decay


def decision_terms(pred: torch.Tensor, label: torch.Tensor, mask: torch.Tensor,
                   cost: torch.Tensor, *, label_scale: torch.Tensor, betas, lambda_: float,
                   tau: float) -> tuple[torch.Tensor, dict[float, torch.Tensor]]:
    """Listwise decision loss (mean over betas and pairs) and per-beta regret [B] (nan for pairs
    with fewer than two reachable labelled cells or no positive exact score)."""
    B = pred.shape[0]
    valid = (mask & torch.isfinite(cost)).reshape(B, -1)
    usable = valid.sum(1) >= 2
    losses, regrets = [], {}
    # the sums mix at their true scale: e + beta x in units of the exploration scale
    ratio = float(label_scale[1] / label_scale[0])
    decay = torch.exp(-lambda_ * torch.nan_to_num(cost.float(), posinf=1e4).clamp(0, 1e4))
    label, pred = label.float(), pred.float()
    for beta in betas:
        w = float(beta) * ratio
        t = combined_scores(label, decay, w).reshape(B, -1)
        p = combined_scores(pred, decay, w).reshape(B, -1)
        neg = torch.finfo(t.dtype).min
        t_m = torch.where(valid, t, torch.full_like(t, neg))
        best = t_m.amax(1)
        ok = usable & (best > 0)
        norm = torch.where(ok, best, torch.ones_like(best)).unsqueeze(1)
        pick = torch.where(valid, p, torch.full_like(p, neg)).argmax(1)
        got = t.gather(1, pick[:, None])[:, 0]
        reg = torch.where(ok, (best - got) / norm[:, 0], torch.full_like(best, float("nan")))
        regrets[float(beta)] = reg.detach()
        if ok.any():
            tl = torch.where(valid, t / norm / tau, torch.full_like(t, -1e4))
            pl = torch.where(valid, p / norm / tau, torch.full_like(p, -1e4))
            target = torch.softmax(tl, 1)
            kl = (target * (torch.log_softmax(tl, 1) - torch.log_softmax(pl, 1))).sum(1)
            losses.append(kl[ok].mean())
    loss = torch.stack(losses).mean() if losses else pred.sum() * 0.0
    return loss, regrets


class PoloNetSystem(L.LightningModule):
    """Trains ``net`` to predict normalised POLo sums.

    Args:
        net: the :class:`PoloUNet` (not saved as a hyperparameter; its kwargs are).
        model_kwargs: the keyword arguments ``net`` was built with (stored for export).
        label_scale: per-channel label divisor (stored in the checkpoint as a buffer).
        lr, weight_decay: AdamW.
        warmup_steps: linear warm-up, then cosine decay to ``lr * min_lr_ratio`` by
            ``total_steps`` (0: constant learning rate after warm-up).
        loss: every field of :class:`LossParams` (checked there).
    """

    def __init__(self, *, net: nn.Module, model_kwargs: dict, label_scale: list[float],
                 lr: float, weight_decay: float, warmup_steps: int, total_steps: int,
                 min_lr_ratio: float = 0.05, **loss):
        super().__init__()
        check_range("system.lr", lr, 0, lo_open=True)
        check_range("system.weight_decay", weight_decay, 0)
        check_range("system.warmup_steps", warmup_steps, 0)
        check_range("system.total_steps", total_steps, 0)
        self.loss = build_params(LossParams, loss, "runner")
        self.save_hyperparameters(ignore=["net"])
        self.net = net
        self.register_buffer("label_scale", torch.tensor(label_scale, dtype=torch.float32))
        self.register_buffer("channel_weight",
                             torch.tensor([1.0, self.loss.exploit_weight]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)

    def _step(self, batch, stage: str) -> torch.Tensor:
        x, y, m, cost = batch
        pred = self.net(x).float()
        mae, per_channel = masked_l1(pred, y, m)
        w = self.channel_weight
        l1 = (per_channel * w).sum() / w.sum()
        hp = self.loss
        need_rank = hp.rank_weight > 0 or stage != "train"
        rank, regrets = (decision_terms(pred, y, m, cost, label_scale=self.label_scale,
                                        betas=hp.betas, lambda_=hp.lambda_, tau=hp.tau)
                         if need_rank else (pred.sum() * 0.0, {}))
        loss = l1 + hp.rank_weight * rank
        bs = x.shape[0]
        if stage == "train":
            self.log("train/loss", loss, prog_bar=True, batch_size=bs)
            self.log("train/l1", l1, batch_size=bs)
            if hp.rank_weight > 0:
                self.log("train/rank", rank, batch_size=bs)
        else:
            self.log(f"{stage}/mae", mae, prog_bar=True, batch_size=bs, sync_dist=True)
            self.log(f"{stage}/mae_explore", per_channel[0], batch_size=bs, sync_dist=True)
            self.log(f"{stage}/mae_exploit", per_channel[1], batch_size=bs, sync_dist=True)
            self.log(f"{stage}/rank", rank, batch_size=bs, sync_dist=True)
            means = []
            for b, r in regrets.items():
                r = r[torch.isfinite(r)]
                if r.numel():
                    self.log(f"{stage}/regret_b{b:g}", r.mean(), batch_size=int(r.numel()),
                             sync_dist=True)
                    means.append(r.mean())
            if means:
                self.log(f"{stage}/regret", torch.stack(means).mean(), prog_bar=True,
                         batch_size=bs, sync_dist=True)
        return loss

    def training_step(self, batch, batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch, batch_idx: int) -> None:
        self._step(batch, "val")

    def test_step(self, batch, batch_idx: int) -> None:
        self._step(batch, "test")

    def configure_optimizers(self):
        hp = self.hparams
        opt = torch.optim.AdamW(self.parameters(), lr=hp.lr, weight_decay=hp.weight_decay)
        warm, total, floor = int(hp.warmup_steps), int(hp.total_steps), float(hp.min_lr_ratio)

        def factor(step: int) -> float:
            if warm and step < warm:
                return (step + 1) / warm
            if total <= warm:
                return 1.0
            t = min(1.0, (step - warm) / max(1, total - warm))
            return floor + (1 - floor) * 0.5 * (1 + math.cos(t * math.pi))

        sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}
