"""POLo entry point: ``python run.py [group=option ...] [key=value ...]`` (see conf/)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import hydra  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from polo.config import register_resolvers, run_from_config  # noqa: E402

register_resolvers()


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig):
    return run_from_config(cfg)


if __name__ == "__main__":
    main()
    # a multirun whose jobs failed (or stopped short) exits non-zero, after its table is written
    from runners.callbacks import sweep_exit_code  # noqa: E402

    raise SystemExit(sweep_exit_code())
