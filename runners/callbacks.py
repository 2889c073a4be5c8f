"""Hydra callbacks. ``TableCallback`` writes the results table at the end of every multirun.

Enabled in ``conf/config.yaml``::

    hydra:
      callbacks:
        table:
          _target_: runners.callbacks.TableCallback

It runs in the launching process after all jobs returned (with every launcher: basic, joblib,
submitit, ray), reads the sweep dir and writes ``table.md``, ``table.csv`` and ``curves.png`` into
it. A sweep without episode results (datagen, training) is left alone. Disable it with
``~hydra.callbacks.table`` or ``hydra.callbacks.table.enabled=false``.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from polo.errors import ConfigError
from polo.sweep_jobs import SWEEP_STATUS

log = logging.getLogger(__name__)

_REPO_CONF = Path(__file__).resolve().parent.parent / "conf"


def _conf_dirs(config: DictConfig) -> list[Path]:
    """File-system config dirs of the primary config's search path (conf/ of this repo last)."""
    out = []
    for src in OmegaConf.select(config, "hydra.runtime.config_sources", default=None) or []:
        path = str(src.get("path", ""))
        if str(src.get("schema", "")) == "file" or path.startswith("file://"):
            out.append(Path(path.removeprefix("file://")))
    return [*out, _REPO_CONF]


def load_paper(config: DictConfig, name: str) -> dict | None:
    """Load ``<conf>/<name>.yaml`` (the paper's numbers); None when it is not found."""
    for conf in _conf_dirs(config):
        path = conf / f"{name}.yaml"
        if path.is_file():
            return OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    log.warning("table callback: %s.yaml not found in the config path; no paper numbers", name)
    return None


class SweepNameCallback(Callback):
    """Fix the default sweep-dir name for the whole multirun (see :func:`polo.config.sweep_name`):
    computed from the sweep's own overrides when it starts, before any job resolves it."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from polo.config import SWEEP_NAME_ENV, check_launcher, sweep_name_of
        from polo.sweep_jobs import SWEEP_ID_ENV, new_sweep_id

        try:
            check_launcher(OmegaConf.select(config, "hydra.launcher", default=None))
        except ConfigError as exc:  # Hydra would only warn of an Exception raised here
            print(f"error: {exc}", file=sys.stderr)
            raise SystemExit(2) from None

        os.environ[SWEEP_NAME_ENV] = sweep_name_of(
            OmegaConf.select(config, "hydra.overrides.task", default=[]))
        # the id under which this sweep's jobs record how they ended (polo.sweep_jobs)
        os.environ[SWEEP_ID_ENV] = new_sweep_id()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from polo.config import SWEEP_NAME_ENV

        os.environ.pop(SWEEP_NAME_ENV, None)  # (the sweep id stays for the table callback)


class TableCallback(Callback):
    """Aggregate the sweep dir into the results table when a multirun ends.

    Args:
        enabled: switch the callback off without removing it.
        paper: config name (relative to conf/) of the paper's numbers; None = none.
        plot: write curves.png.
    """

    def __init__(self, *, enabled: bool = True, paper: str | None = "table/paper",
                 plot: bool = True):
        self.enabled, self.paper, self.plot = enabled, paper, plot

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        SWEEP_STATUS.clear()
        if sweep_dir.is_dir():
            from polo.sweep_jobs import sweep_status

            SWEEP_STATUS.update(sweep_status(sweep_dir))
            for key in ("failed", "incomplete"):
                if SWEEP_STATUS[key]:
                    log.error("%d %s job(s) in %s: %s", len(SWEEP_STATUS[key]), key, sweep_dir,
                              ", ".join(Path(p).name for p in SWEEP_STATUS[key]))
        if not self.enabled:
            return
        from polo.metrics.report import write_table

        if not sweep_dir.is_dir() or next(sweep_dir.rglob("episodes.jsonl"), None) is None:
            log.info("table callback: no episode results under %s; no table", sweep_dir)
            return
        paper = load_paper(config, self.paper) if self.paper else None
        # a sweep told to mix code versions (its jobs' runner.accept_code_change) gets a table
        accept = bool(OmegaConf.select(config, "runner.accept_code_change", default=False))
        try:
            write_table(sweep_dir, paper=paper, plot=self.plot, accept_code_change=accept)
        except Exception as exc:  # noqa: BLE001 - the sweep's results stay; say how to redo it
            SWEEP_STATUS["table_failed"] = str(exc)  # the sweep exits 1
            log.error("table callback failed (%s); rerun it with: python run.py runner=table "
                      "runner.sweep_dir=%s%s", exc, sweep_dir,
                      "" if accept else " (runner.accept_code_change=true to mix code versions)")
            return
        log.info("results table: %s", sweep_dir / "table.md")
