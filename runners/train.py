"""``runner=train``: train POLoNet with Lightning on datagen pairs; export ``polonet.pt``.

Checkpoints (``<output_dir>/checkpoints/last.ckpt`` + the best by ``val/mae``) make a run
resumable: re-running the same command continues from ``last.ckpt`` (``ckpt_path="last"``).
At the end the best weights are exported as a plain ``polonet-v1`` checkpoint
(:mod:`polo.learning.checkpoint`) to ``<output_dir>/polonet.pt`` and, if ``export_path`` is set,
there too (e.g. ``polo/assets/polonet/polonet.pt``). Several devices: set ``devices``,
``accelerator`` and ``strategy: ddp`` (``num_nodes`` for a cluster).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict
from pathlib import Path

import torch

from polo.errors import ConfigError, build_params, check_choice, check_int, check_range
from polo.learning.precision import lightning_precision
from polo.learning.system import LossParams, PoloNetSystem
from polo.learning.training import (
    EpochExport,
    export,
    fit_metrics,
    load_initial_weights,
    total_steps,
    train_logger,
)
from polo.provenance import display_path, strip_cwd

log = logging.getLogger(__name__)


class TrainRunner:
    """Train POLoNet.

    Args:
        net: the :class:`PoloUNet` (``model=unet`` / ``model=unet_noskip``).
        data: the :class:`PoloNetDataModule`.
        logger: the project's logger node (None: CSV logs only).
        output_dir: run directory (checkpoints, logs, export).
        max_epochs, max_steps, max_time_min: stop at whichever comes first (None/-1: unused).
        lr, weight_decay, warmup_steps: optimiser (cosine decay over the run's steps).
        accelerator, devices, strategy, num_nodes: Lightning Trainer settings.
        precision: ``auto`` (bf16 autocast where the device runs bf16 natively, else fp32),
            ``bf16``, ``fp32``, or any Lightning precision string (``16-mixed``, ...).
        num_threads: torch CPU threads (None: torch's default).
        monitor: the validation metric that selects the exported checkpoint (``val/regret``:
            mean decision regret over ``betas``; ``val/mae``).
        init_checkpoint: start from the weights of this ``polonet-v1`` file (same architecture;
            e.g. the shipped model) instead of a random initialisation (None).
        export_path: also copy the exported checkpoint here (None: only the run dir).
        export_epochs: also export every epoch's weights to ``<output_dir>/epochs/epoch-NNN.pt``
            (small ``polonet-v1`` files: the MAE / regret-vs-epochs curve evaluates them).
        resume: continue from ``last.ckpt`` when the run dir has one.
        fast_dev_run: one batch of train/val (smoke test).
        loss: the loss and validation regret, every field of
            :class:`polo.learning.system.LossParams` (exploit_weight, rank_weight, betas,
            lambda_, tau; checked there).
    """

    def __init__(
        self,
        *,
        net,
        data,
        output_dir: str,
        logger,
        max_epochs: int,
        max_steps: int,
        max_time_min: float | None,
        lr: float,
        weight_decay: float,
        warmup_steps: int,
        accelerator: str,
        devices: int | str,
        strategy: str,
        num_nodes: int,
        precision: str,
        num_threads: int | None,
        check_val_every_n_epoch: int,
        val_check_interval: int | None,
        log_every_n_steps: int,
        monitor: str,
        init_checkpoint: str | None,
        export_path: str | None,
        export_epochs: bool,
        resume: bool,
        fast_dev_run: bool,
        progress: bool,
        seed: int,
        config: dict | None = None,
        **loss,
    ):
        self.loss = build_params(LossParams, loss, "runner")
        max_epochs = check_int("runner.max_epochs", max_epochs, 1)
        if max_steps != -1:
            max_steps = check_int("runner.max_steps", max_steps, 1)
        if max_time_min is not None:
            check_range("runner.max_time_min", max_time_min, 0, lo_open=True)
        check_choice("runner.accelerator", accelerator, ("cpu", "gpu", "cuda", "mps", "auto"))
        num_nodes = check_int("runner.num_nodes", num_nodes, 1)
        if num_threads is not None:
            num_threads = check_int("runner.num_threads", num_threads, 1)
        if not isinstance(net, torch.nn.Module):
            raise ConfigError("runner.net", f"expected a torch module, got {type(net).__name__}")
        self.net, self.data, self.logger = net, data, logger
        # the exported checkpoint rebuilds the network from these
        self.model_kwargs = dict(getattr(net, "config", {}))
        self.output_dir = Path(output_dir)
        self.max_epochs, self.max_steps, self.max_time_min = max_epochs, max_steps, max_time_min
        self.lr, self.weight_decay, self.warmup_steps = lr, weight_decay, warmup_steps
        self.accelerator, self.devices, self.strategy = accelerator, devices, strategy
        self.num_nodes, self.num_threads = num_nodes, num_threads
        self.precision = lightning_precision(str(precision), accelerator)
        self.check_val_every_n_epoch = check_val_every_n_epoch
        if val_check_interval is not None:
            val_check_interval = check_int("runner.val_check_interval", val_check_interval, 1)
        self.val_check_interval = val_check_interval
        self.log_every_n_steps = log_every_n_steps
        check_choice("runner.monitor", monitor, ("val/regret", "val/mae", "val/rank"))
        self.monitor = monitor
        self.init_checkpoint = init_checkpoint
        self.export_path = export_path
        self.export_epochs = bool(export_epochs)
        self.resume, self.fast_dev_run, self.progress = resume, fast_dev_run, progress
        self.seed = seed
        self.config = config or {}

    def run(self) -> dict:
        import lightning as L
        from lightning.pytorch.callbacks import LearningRateMonitor, ModelCheckpoint

        if self.num_threads is not None:
            torch.set_num_threads(int(self.num_threads))
        L.seed_everything(self.seed, workers=True)
        self.output_dir.mkdir(parents=True, exist_ok=True)
        self.data.setup("fit")
        system = PoloNetSystem(net=self.net, model_kwargs=self.model_kwargs,
                               label_scale=self.data.label_scale, lr=self.lr,
                               weight_decay=self.weight_decay, warmup_steps=self.warmup_steps,
                               total_steps=total_steps(
                                   len(self.data.splits["train"]), self.data.batch_size,
                                   devices=self.devices, num_nodes=self.num_nodes,
                                   max_epochs=self.max_epochs, max_steps=self.max_steps),
                               **asdict(self.loss))
        ckpt_dir = self.output_dir / "checkpoints"
        if self.init_checkpoint and not (ckpt_dir / "last.ckpt").exists():
            load_initial_weights(system.net, self.init_checkpoint, self.model_kwargs)
        best_cb = ModelCheckpoint(dirpath=ckpt_dir, filename="best-{epoch:03d}",
                                  monitor=self.monitor, mode="min", save_top_k=1,
                                  save_last=True)
        lg = False if self.fast_dev_run else train_logger(self.logger, self.output_dir)
        callbacks = [best_cb] + ([LearningRateMonitor("step")] if lg else [])
        if self.export_epochs and not self.fast_dev_run:
            callbacks.append(EpochExport(self.output_dir / "epochs", self.model_kwargs,
                                         self.data.label_scale,
                                         by_step=self.val_check_interval is not None))
        max_time = ({"minutes": float(self.max_time_min)} if self.max_time_min else None)
        trainer = L.Trainer(
            accelerator=self.accelerator, devices=self.devices, strategy=self.strategy,
            num_nodes=self.num_nodes, precision=self.precision, max_epochs=self.max_epochs,
            max_steps=self.max_steps, max_time=max_time, default_root_dir=str(self.output_dir),
            callbacks=callbacks, logger=lg,
            log_every_n_steps=self.log_every_n_steps,
            # every val_check_interval optimizer steps across epochs when set (equal validation
            # cadence for every train-set size), else at the end of every n-th epoch
            check_val_every_n_epoch=(None if self.val_check_interval
                                     else self.check_val_every_n_epoch),
            val_check_interval=self.val_check_interval,
            fast_dev_run=self.fast_dev_run, enable_progress_bar=self.progress,
            enable_model_summary=False, deterministic=False,
        )
        ckpt = "last" if self.resume and (ckpt_dir / "last.ckpt").exists() else None
        if ckpt:
            log.info("resuming from %s", ckpt_dir / "last.ckpt")
        t0 = time.time()
        trainer.fit(system, datamodule=self.data, ckpt_path=ckpt)
        wall = time.time() - t0
        if not trainer.is_global_zero:
            return {}
        best = best_cb.best_model_path
        if best and not self.fast_dev_run:
            state = torch.load(best, map_location="cpu", weights_only=False)["state_dict"]
            system.load_state_dict(state)
        metrics = fit_metrics(trainer, best_cb, self.monitor)
        info = {"data_dir": display_path(self.data.data_dir),
                "train_pairs": len(self.data.splits["train"]),
                "val_pairs": len(self.data.splits["val"]),
                "epochs": int(trainer.current_epoch), "global_step": int(trainer.global_step),
                "fit_seconds_this_session": round(wall, 1), "augment": self.data.augment,
                "precision": self.precision, "monitor": self.monitor,
                "init_checkpoint": (display_path(self.init_checkpoint)
                                    if self.init_checkpoint else None), **asdict(self.loss),
                "labels": self.data.label_config,
                "config": strip_cwd(self.config)}
        summary = export(system, self.output_dir, self.export_path,
                         model_kwargs=self.model_kwargs, label_scale=self.data.label_scale,
                         metrics=metrics, info=info)
        (self.output_dir / "train_summary.json").write_text(json.dumps(summary, indent=1))
        log.info("POLoNet: %s", json.dumps(metrics))
        return summary
