"""``logger=wandb``: experiment logging with Weights & Biases, offline by default.

Offline mode needs no account and no network: the run is written under
``<output_dir>/wandb/offline-run-*/`` (inside the Hydra run dir, next to ``episodes.jsonl``) and
can be uploaded later with ``wandb sync <that folder>``. A run dir is one wandb run: its id is a
digest of the run dir's path (:func:`run_id`), so a resumption logs into the same run (a new
``offline-run-*`` folder with the same id, which ``wandb sync`` merges). ``mode=disabled`` keeps
the calls but writes nothing; ``logger=none`` removes the logger altogether.

``WandbLogger`` implements :class:`polo.types.Logger` for the eval runner; ``lightning_logger``
gives Lightning's own ``WandbLogger`` with the same settings for the training runners.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from polo.errors import ConfigError, check_choice

log = logging.getLogger(__name__)

MODES = ("offline", "online", "disabled")


def _settings(silent: bool, system_stats: bool):
    import wandb

    return wandb.Settings(
        silent=silent,
        quiet=silent,
        console="off",  # stdout stays the terminal's; the run dir already has the job log
        x_disable_stats=not system_stats,  # no CPU/memory sampling thread unless asked for
        disable_git=True,  # the code version is recorded with the results already
        save_code=False,
    )


def run_id(output_dir: str) -> str:
    """The wandb run id of a run dir (a digest of its real path): resuming the run dir logs into
    the same wandb run (``resume="allow"``) instead of starting a new one."""
    import os

    from polo.provenance import digest

    return digest(os.path.realpath(str(output_dir)), 16)


def logged_config(config: dict) -> dict:
    """``config`` without the runner's copies of the top-level component nodes (``runner.sim``
    is ``sim`` again once resolved), so wandb shows each setting once."""
    runner = config.get("runner")
    if not isinstance(runner, dict):
        return config
    kept = {k: v for k, v in runner.items() if not (k in config and config[k] == v)}
    return {**config, "runner": kept}


def _check(project: str, mode: str) -> None:
    check_choice("logger.mode", mode, MODES)
    if not project or not isinstance(project, str):
        raise ConfigError("logger.project", f"expected a non-empty name, got {project!r}")


class WandbLogger:
    """Logs eval metrics and tables to a wandb run (implements :class:`polo.types.Logger`).

    Args:
        project: wandb project name.
        mode: ``offline`` (as ``logger=wandb`` sets it: files only, no network, no account),
            ``online`` (needs a logged-in account) or ``disabled`` (no-op run).
        entity: wandb entity (team / user) for online runs; None = the account's default.
        tags: tags of the run.
        job_type: wandb job type (e.g. ``eval``, ``train``).
        silent: suppress wandb's console output.
        system_stats: sample CPU / memory usage into the run (off: it costs a thread).
    """

    def __init__(
        self,
        *,
        project: str,
        mode: str,
        entity: str | None,
        tags: list[str] | None,
        job_type: str,
        silent: bool,
        system_stats: bool,
    ):
        _check(project, mode)
        self.project, self.mode, self.entity = project, mode, entity
        self.tags = list(tags) if tags else None
        self.job_type, self.silent, self.system_stats = job_type, silent, system_stats
        self.run = None

    @property
    def run_dir(self) -> str | None:
        """Folder of the current run's files (None before start and in disabled mode)."""
        if self.run is None or self.mode == "disabled":
            return None
        return self.run.dir.rsplit("/files", 1)[0]

    def start(self, *, name: str, config: dict, output_dir: str, group: str | None = None) -> None:
        import wandb

        if self.run is not None:  # a previous job in this process never finished
            self.finish(1)
        self.run = wandb.init(
            project=self.project,
            entity=self.entity,
            name=name,
            group=group,
            job_type=self.job_type,
            tags=self.tags,
            config=logged_config(config),
            dir=output_dir,
            mode=self.mode,
            id=run_id(output_dir),  # one wandb run per run dir, across resumes
            resume="allow",
            reinit="create_new",  # several runs in one process (multirun, tests) stay apart
            settings=_settings(self.silent, self.system_stats),
        )

    def log(self, metrics: dict[str, float], step: int | None = None) -> None:
        if self.run is None:
            raise RuntimeError("WandbLogger.log called before start()")
        # NaN (e.g. a mean over no episodes) is kept as None, which wandb shows as missing
        clean = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                 for k, v in metrics.items()}
        self.run.log(clean, step=step)

    def log_table(self, key: str, rows: list[dict]) -> None:
        import wandb

        if self.run is None:
            raise RuntimeError("WandbLogger.log_table called before start()")
        columns: list[str] = []
        for row in rows:
            columns += [k for k in row if k not in columns]
        data = [[_cell(row.get(c)) for c in columns] for row in rows]
        self.run.log({key: wandb.Table(columns=columns, data=data)})

    def finish(self, exit_code: int = 0) -> None:
        run, self.run = self.run, None
        if run is None:
            return
        try:
            run.finish(exit_code=exit_code)
        except Exception:
            if exit_code == 0:
                raise
            # the job is failing already: do not hide its error behind the logger's
            log.exception("wandb: closing the run of a failed job failed too")


def _cell(v: Any) -> Any:
    if isinstance(v, (list, tuple, dict)):
        return str(v)
    return v


def lightning_logger(
    output_dir: str,
    *,
    project: str,
    mode: str,
    tags: list[str] | None,
    silent: bool,
    system_stats: bool,
    name: str | None = None,
    group: str | None = None,
    job_type: str = "train",
    log_model: bool = False,
    **kwargs: Any,
):
    """A ``lightning.pytorch.loggers.WandbLogger`` set up like :class:`WandbLogger` (the
    ``logger=wandb`` node's settings), files under ``<output_dir>/wandb/``. ``kwargs`` go to
    ``wandb.init``."""
    _check(project, mode)
    from lightning.pytorch.loggers import WandbLogger as LightningWandbLogger

    # mode goes straight to wandb.init (Lightning's offline=True would set WANDB_MODE globally)
    return LightningWandbLogger(
        name=name,
        save_dir=output_dir,
        project=project,
        log_model=log_model,
        mode=mode,
        group=group,
        job_type=job_type,
        tags=tags,
        reinit="create_new",
        settings=_settings(silent, system_stats),
        **{"id": run_id(output_dir), "resume": "allow", **kwargs},  # one run per run dir
    )
