"""POLo entry point: ``python run.py [group=option ...] [key=value ...]`` (see conf/)."""

import os
import signal
import sys

os.environ.setdefault("MUJOCO_GL", "egl")
# Hydra raises its composition errors (unknown option or key) instead of printing them, so that
# they end in one line and exit 2 like every other bad input (polo.config.composition_error)
os.environ.setdefault("HYDRA_FULL_ERROR", "1")

import hydra  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from polo.config import (  # noqa: E402
    composition_error,
    os_error_line,
    register_resolvers,
    run_from_config,
)

register_resolvers()


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig):
    return run_from_config(cfg)


def _terminated(signum, frame):
    """SIGTERM (a cluster's preemption, ``kill``): one line, exit 143, as Ctrl-C does."""
    print("terminated (results written so far are kept; the same command resumes)",
          file=sys.stderr)
    raise SystemExit(143)


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, _terminated)
    try:
        main()
    except KeyboardInterrupt:
        print("interrupted (results written so far are kept; the same command resumes)",
              file=sys.stderr)
        raise SystemExit(130) from None
    except Exception as exc:  # noqa: BLE001 - bad input becomes one line, a crash its traceback
        line = composition_error(exc) or os_error_line(exc)
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        raise SystemExit(2) from None
    # a multirun whose jobs failed (or stopped short) exits non-zero, after its table is written
    from runners.callbacks import sweep_exit_code  # noqa: E402

    raise SystemExit(sweep_exit_code())
