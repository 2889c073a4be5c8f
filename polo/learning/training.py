"""The pieces of a POLoNet training run (``runner=train``) around Lightning's ``Trainer``: its
logger, the run's step count (the learning-rate schedule's horizon), initial weights from a
``polonet-v1`` file, the per-validation export callback, and the final export of the best weights
with the run's summary."""

from __future__ import annotations

import logging
from pathlib import Path

import torch
from lightning.pytorch.callbacks import Callback

from polo.errors import ConfigError
from polo.learning.checkpoint import load_checkpoint, save_checkpoint
from polo.provenance import code_version

log = logging.getLogger(__name__)


def train_logger(logger, output_dir: Path):
    """The Lightning logger: the project's (wandb offline) when ``logger`` is set and
    ``polo.loggers.lightning_logger`` exists, else a CSVLogger in the run dir."""
    from lightning.pytorch.loggers import CSVLogger

    if logger is not None:
        try:
            from polo.loggers import lightning_logger as make
        except ImportError:
            make = None
        keys = ("project", "mode", "tags", "silent", "system_stats")  # the logger=wandb settings
        if make is not None and all(hasattr(logger, k) for k in keys):
            kw = {k: getattr(logger, k) for k in keys}
            return make(str(output_dir), job_type="train", name=output_dir.name[:120], **kw)
    return CSVLogger(str(output_dir), name="lightning_logs")


class EpochExport(Callback):
    """Export the weights at the end of every validation epoch (rank 0) with its val metrics."""

    def __init__(self, out_dir: Path, model_kwargs: dict, label_scale, by_step: bool = False):
        self.out_dir, self.model_kwargs, self.label_scale = out_dir, model_kwargs, label_scale
        self.by_step = by_step  # step-NNNNNN.pt (validation every n steps) instead of epoch-NNN.pt

    def on_validation_end(self, trainer, pl_module):
        if trainer.sanity_checking or not trainer.is_global_zero:
            return
        metrics = {k: float(v) for k, v in trainer.callback_metrics.items()
                   if k.startswith("val/")}
        name = (f"step-{trainer.global_step:06d}.pt" if self.by_step
                else f"epoch-{trainer.current_epoch:03d}.pt")
        save_checkpoint(self.out_dir / name,
                        net=pl_module.net, model_kwargs=self.model_kwargs,
                        label_scale=self.label_scale, metrics=metrics,
                        info={"epoch": int(trainer.current_epoch),
                              "global_step": int(trainer.global_step)})


def total_steps(train_pairs: int, batch_size: int, *, devices, num_nodes: int, max_epochs: int,
                max_steps: int) -> int:
    """Optimizer steps of the run: batches per epoch split over the devices, times the epochs,
    at most ``max_steps`` (when > 0)."""
    per_epoch = -(-train_pairs // batch_size)
    world = 1 if devices in ("auto", -1) else int(devices) * int(num_nodes)
    per_epoch = -(-per_epoch // max(1, world))
    total = per_epoch * max_epochs
    return min(total, max_steps) if max_steps > 0 else total


def load_initial_weights(net: torch.nn.Module, path: str, model_kwargs: dict) -> None:
    """Load the weights of the ``polonet-v1`` file ``path`` into ``net`` (the same network, or
    a one-line error for ``runner.init_checkpoint``)."""
    init, meta = load_checkpoint(path)
    if dict(meta["model"]) != model_kwargs:
        raise ConfigError("runner.init_checkpoint", f"{path} holds a different network "
                          f"({meta['model']}) than model= ({model_kwargs})")
    net.load_state_dict(init.state_dict())
    log.info("initialised from %s", path)


def fit_metrics(trainer, best_cb, monitor: str) -> dict:
    """The run's last train/val metrics and the best value of ``monitor``."""
    metrics = {k: float(v) for k, v in trainer.callback_metrics.items()
               if k.startswith(("val/", "train/"))}
    if best_cb.best_model_score is not None:
        metrics[f"{monitor}_best"] = float(best_cb.best_model_score)
    return metrics


def export(system, output_dir: Path, export_path: str | None, *, model_kwargs: dict,
           label_scale, metrics: dict, info: dict) -> dict:
    """Save ``system``'s network as ``polonet-v1`` to ``<output_dir>/polonet.pt`` (and to
    ``export_path`` when set); return the run's summary (``train_summary.json``)."""
    kw = {"net": system.net, "model_kwargs": model_kwargs, "label_scale": label_scale,
          "metrics": metrics, "info": info}
    out = save_checkpoint(output_dir / "polonet.pt", **kw)
    if export_path:
        save_checkpoint(export_path, **kw)
    return {"checkpoint": str(out), "export_path": export_path, "metrics": metrics,
            "code_version": code_version(), **{k: v for k, v in info.items() if k != "config"}}
