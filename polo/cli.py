"""The command line: ``python run.py ...``, ``python -m polo ...`` and the ``polo`` script.

``main`` runs the Hydra app on ``conf/``; every failure that is the user's or the machine's
(unknown option, bad value, full disk, Ctrl-C, SIGTERM) ends in one line and its exit status
(docs/integrity.md). ``--help`` prints the runners with an example each and the config groups
(Hydra's own help: ``--hydra-help``).
"""

from __future__ import annotations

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
    CONF_DIR,
    composition_error,
    os_error_line,
    register_resolvers,
    run_from_config,
)

# runner -> (an example command line, what it writes); the help test composes every example
RUNNER_EXAMPLES = {
    "eval": ("agent=polonet agent.beta=3 runner.episodes=5",
             "episodes.jsonl, summary.json (and .rrd recordings with recorder=rerun)"),
    "table": ("runner=table runner.sweep_dir=docs/results/test200",
              "table.md, table.csv, curves.png, claims.json of a sweep dir"),
    "house": ("runner=house sim.seed=20001", "a top-down picture and the MJCF of one house"),
    "datagen": ("runner=datagen runner.splits.train=4 runner.splits.val=1 runner.splits.test=1",
                "POLoNet training pairs labelled by exact POLo"),
    "train": ("runner=train", "POLoNet trained with Lightning, exported as polonet.pt"),
    "eval_polonet": ("runner=eval_polonet", "POLoNet's test-set MAE and decision regret"),
    "demos": ("runner=demos runner.episodes=2", "expert demonstrations for the RL baseline"),
    "train_rl": ("runner=train_rl", "the RL baseline: behaviour cloning, then PPO"),
}
INTERNAL_GROUPS = ("agent/base",)  # shared bases of other options, not choices of their own


def config_groups() -> dict[str, list[str]]:
    """``{group: [options]}`` of ``conf/``, the internal groups left out."""
    out: dict[str, list[str]] = {}
    for path in sorted(CONF_DIR.rglob("*.yaml")):
        group = path.parent.relative_to(CONF_DIR).as_posix()
        if group != "." and group not in INTERNAL_GROUPS:
            out.setdefault(group, []).append(path.stem)
    if "hydra/launcher" in out:  # Hydra's own and the joblib plugin's, beside the project's
        out["hydra/launcher"] = ["basic", "joblib", *out["hydra/launcher"]]
    return out


def help_text() -> str:
    """What ``--help`` prints."""
    lines = ["POLo: object-goal navigation with the Probable Object Location score.", "",
             "usage: python run.py [group=option ...] [key=value ...]   (also: python -m polo, "
             "polo)", "       python run.py -m key=a,b ...             (a sweep: one job each, "
             "then the results table)", "", "Runners (runner=<name>; eval is the default):"]
    width = max(len(k) for k in RUNNER_EXAMPLES)
    for name, (example, writes) in RUNNER_EXAMPLES.items():
        lines += [f"  {name:<{width}}  {writes}", f"  {'':<{width}}  python run.py {example}"]
    lines += ["", "Config groups (group=option):"]
    for group, options in config_groups().items():
        shown = ", ".join(options) if len(options) <= 12 else (
            ", ".join(options[:12]) + f", ... ({len(options)} in conf/{group}/)")
        lines.append(f"  {group}: {shown}")
    lines += ["", "The paper's table:  python run.py experiment=paper_table hydra/launcher=joblib",
              "A composed config:  python run.py --cfg job [overrides]",
              "A recording as GIF: polo-export-rrd <run dir>/recordings/<episode>.rrd",
              "Hydra's own help:   python run.py --hydra-help", "Docs: README.md, docs/"]
    return "\n".join(lines)


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _app(cfg: DictConfig):
    return run_from_config(cfg)


def _terminated(signum, frame):
    """SIGTERM (a cluster's preemption, ``kill``): one line, exit 143, as Ctrl-C does."""
    print("terminated (results written so far are kept; the same command resumes)",
          file=sys.stderr)
    raise SystemExit(143)


def main() -> None:
    """Run the app on ``sys.argv``; exit with its status."""
    if any(a in ("--help", "-h") for a in sys.argv[1:]):
        print(help_text())
        raise SystemExit(0)
    register_resolvers()
    signal.signal(signal.SIGTERM, _terminated)
    try:
        _app()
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
    from polo.sweep_jobs import sweep_exit_code

    raise SystemExit(sweep_exit_code())
