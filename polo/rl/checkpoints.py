"""The files of a ``runner=train_rl`` run directory: ``checkpoints/`` (``bc.zip``,
``ppo_<timesteps>.zip``), ``train_log.jsonl``, ``policy.zip``, ``train_config.json`` and
``train_summary.json``; saving and pruning checkpoints, seeding an empty run directory from a
policy file, the training log's rows."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterable
from pathlib import Path

from polo.rl.curves import read_train_log
from polo.rl.heads import save_model
from polo.rl.training import CHECKPOINT_RE

log = logging.getLogger(__name__)

BC_CHECKPOINT = "bc.zip"


class RunFiles:
    """The paths and files of one training run directory.

    Args:
        output_dir: the run directory.
        keep_checkpoints: how many of the newest ``ppo_<timesteps>.zip`` are kept.
    """

    def __init__(self, output_dir: str | Path, keep_checkpoints: int):
        self.output_dir = Path(output_dir)
        self.keep_checkpoints = int(keep_checkpoints)

    @property
    def checkpoint_dir(self) -> Path:
        return self.output_dir / "checkpoints"

    @property
    def bc_path(self) -> Path:
        return self.checkpoint_dir / BC_CHECKPOINT

    @property
    def policy_path(self) -> Path:
        return self.output_dir / "policy.zip"

    @property
    def log_path(self) -> Path:
        return self.output_dir / "train_log.jsonl"

    def save_checkpoint(self, model) -> Path:
        """Write ``checkpoints/ppo_<timesteps>.zip`` atomically; prune old ones."""
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        path = self.checkpoint_dir / f"ppo_{model.num_timesteps}.zip"
        save_model(model, path)
        ckpts = sorted(
            (int(m.group(1)), p)
            for p in self.checkpoint_dir.iterdir()
            if (m := CHECKPOINT_RE.match(p.name))
        )
        for _, old in ckpts[: -self.keep_checkpoints]:
            old.unlink(missing_ok=True)
        return path

    def read_log(self) -> list[dict]:
        return read_train_log(self.log_path)

    def write_log(self, rows: Iterable[dict]) -> None:
        """Replace the training log by ``rows``."""
        self.log_path.write_text("".join(json.dumps(r) + "\n" for r in rows))

    def keep_log_rows(self, keep: Callable[[dict], bool]) -> list[dict]:
        """Drop the log's rows ``keep`` refuses; the rows kept."""
        rows = [r for r in self.read_log() if keep(r)]
        self.write_log(rows)
        return rows

    def append_log(self, row: dict, logger=None) -> None:
        """One row more in the training log; its ``train/*`` metrics go to ``logger`` too."""
        with open(self.log_path, "a") as f:
            f.write(json.dumps(row) + "\n")
        if logger is not None:
            logger.log(
                {k: v for k, v in row.items() if k.startswith("train/") and v is not None},
                step=row["timesteps"],
            )

    def seed_from(self, path: Path) -> tuple[int, Path]:
        """Start an empty run dir from a committed policy (``runner.resume_from``): the policy
        becomes ``checkpoints/ppo_<its timesteps>.zip`` and the ``train_log.jsonl`` beside it (if
        any) the run's log, so the run continues that training where it stopped."""
        import shutil
        import zipfile

        from polo.rl.policy import zip_data

        try:
            steps = int(zip_data(path)["num_timesteps"])
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
            from polo.errors import CheckpointError

            raise CheckpointError(f"runner.resume_from: {path} is not a policy zip of "
                                  f"runner=train_rl ({type(exc).__name__})") from None
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        dest = self.checkpoint_dir / f"ppo_{steps}.zip"
        shutil.copyfile(path, dest)
        log_src = path.parent / "train_log.jsonl"
        if log_src.is_file() and not self.log_path.exists():
            shutil.copyfile(log_src, self.log_path)
        log.info("train_rl: run dir seeded from %s (%d timesteps)", path, steps)
        return steps, dest
