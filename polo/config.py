"""Glue between Hydra and the library: build the runner from the composed config and run it."""

from __future__ import annotations

import hashlib
import logging
import math
import numbers
import os
import re
import sys
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import InterpolationToMissingValueError, MissingMandatoryValue

from polo.errors import ConfigError, PoloError, RunDirBusy
from polo.results import write_text_atomic

log = logging.getLogger("polo")


def nothing():
    """Config target for the ``none`` option of optional groups (recorder, logger)."""
    return None


MAX_DIRNAME = 200


def dirname(override_dirname: str) -> str:
    """Run-dir name from the command-line overrides ('default' when there are none). A name
    longer than 200 characters keeps its first 183 and ends in a hash of the whole, so two
    configs that differ only past the cut still get different directories."""
    items = _ITEM.split(override_dirname) if override_dirname else []
    name = ",".join(i for i in items if _names_the_dir(i)) or "default"
    name = name.replace("/", "_")
    if len(name) > MAX_DIRNAME:
        digest = hashlib.sha256(name.encode()).hexdigest()[:16]
        name = f"{name[:MAX_DIRNAME - 17]}-{digest}"
    return name


SWEEP_NAME_ENV = "POLO_SWEEP_NAME"


def sweep_name(task_overrides) -> str:
    """Sweep-dir name from the multirun's command-line overrides: the same ``-m`` command maps to
    the same directory, so repeating it resumes instead of re-running every job.

    Hydra resolves ``hydra.sweep.dir`` again inside every job, where ``hydra.overrides.task``
    holds that job's overrides only; :class:`runners.callbacks.SweepNameCallback` therefore stores
    the sweep-level name in ``$POLO_SWEEP_NAME`` when the multirun starts (jobs inherit it)."""
    fixed = os.environ.get(SWEEP_NAME_ENV)
    return fixed if fixed else sweep_name_of(task_overrides)


# overrides that change how much or how a sweep runs, not what its run dirs hold: the same -m
# command with more episodes (or another job count) resumes the same sweep dir
SWEEP_NAME_EXCLUDE = ("hydra.launcher.n_jobs", "runner.episodes", "runner.progress")
# what is recorded or logged changes no result: neither the option nor its keys name a dir
# (conf/config.yaml leaves `recorder` and `logger` out; their keys are left out here)
OBSERVER_GROUPS = ("recorder", "logger")
# one item of an override_dirname: items are joined by "," and a value may hold commas
_ITEM = re.compile(r",(?=[+~]?[A-Za-z_][\w.@/]*=)")


def _names_the_dir(item: str) -> bool:
    key = item.partition("=")[0].lstrip("+~")
    return key not in OBSERVER_GROUPS and key.split(".")[0] not in OBSERVER_GROUPS


def sweep_name_of(task_overrides) -> str:
    parts = sorted(str(o) for o in (task_overrides or []))
    return dirname(",".join(p for p in parts
                            if p.partition("=")[0].lstrip("+~") not in SWEEP_NAME_EXCLUDE))


def register_resolvers() -> None:
    if not OmegaConf.has_resolver("polo_dirname"):
        OmegaConf.register_new_resolver("polo_dirname", dirname)
    if not OmegaConf.has_resolver("polo_sweepname"):
        OmegaConf.register_new_resolver("polo_sweepname", sweep_name)


def _chain(exc: BaseException, limit: int = 10):
    """``exc`` and the exceptions behind it (Hydra wraps errors raised during instantiate)."""
    for _ in range(limit):
        if exc is None:
            return
        yield exc
        exc = exc.__cause__ or exc.__context__


_MISSING = re.compile(r"Missing mandatory value: ([\w.\[\]]+)")


def _user_error(exc: BaseException) -> PoloError | None:
    """The PoloError behind an exception, if any; a config value left at ``???`` (directly or
    through an interpolation) counts as one."""
    for e in _chain(exc):
        if isinstance(e, PoloError):
            return e
        m = _MISSING.search(str(e)) if isinstance(e, (MissingMandatoryValue,
                                                       InterpolationToMissingValueError)) else None
        if m:
            return ConfigError(m.group(1), f"has no value; set it on the command line "
                                           f"({m.group(1)}=...)")
    return None


def _root(exc: BaseException) -> BaseException:
    """The innermost cause of an exception chain."""
    return list(_chain(exc))[-1]


def objective_of(result, key: str | None):
    """What a run returns to Hydra: the runner's ``result`` itself, or, with the config's
    ``objective`` set to one of its keys, that value as a float (the objective of an optimising
    sweeper such as Optuna's, which needs a number per job)."""
    if key is None:
        return result
    value = result.get(key) if isinstance(result, Mapping) else None
    if not isinstance(value, numbers.Real):
        keys = sorted(k for k, v in result.items() if isinstance(v, numbers.Real)) if isinstance(
            result, Mapping) else []
        raise ConfigError("objective", f"{key!r} is not a number the runner returns (numbers: "
                                       f"{', '.join(keys) or 'none'})")
    return float(value)


def check_launcher(launcher) -> None:
    """ConfigError for launcher settings that would fail inside the launcher with its own
    traceback: joblib's ``n_jobs`` must be a whole number other than 0 (-1: every core)."""
    if launcher is None or "joblib" not in str(launcher.get("_target_", "")):
        return
    n = launcher.get("n_jobs")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n == 0):
        raise ConfigError("hydra.launcher.n_jobs", f"{n!r} runs no job; give how many jobs "
                          "run at once (a positive whole number, or -1 for every core)")


def composition_error(exc: BaseException) -> str | None:
    """One line for an error Hydra raises while composing the command line's config (an unknown
    option or key, an override it cannot parse), else None. ``run.py`` prints it and exits 2, as
    for every other bad input."""
    from hydra.errors import (
        ConfigCompositionException,
        MissingConfigException,
        OverrideParseException,
    )

    if not isinstance(exc, (ConfigCompositionException, MissingConfigException,
                            OverrideParseException)):
        return None
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    head = lines[0] if lines else type(exc).__name__
    head = head.removeprefix("In 'config': ")
    if isinstance(exc, MissingConfigException) and getattr(exc, "options", None):
        return f"{head} (choices: {', '.join(exc.options)})"
    cause = exc.__cause__
    why = str(cause).splitlines()[0].strip() if cause is not None and str(cause) else ""
    hint = next((ln for ln in lines[1:] if ln.startswith(("To append", "1. "))), "")
    return "; ".join(x for x in (head.rstrip("."), why, hint) if x)


def os_error_line(exc: BaseException) -> str | None:
    """One line for a file-system error that is the machine's state, not a bug (a full or
    read-only disk, no permission), wherever it was raised (also inside Hydra's own set-up of
    the run dir), else None."""
    import errno

    for e in _chain(exc):
        if isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EROFS, errno.EACCES,
                                                  errno.EDQUOT, errno.EPERM):
            where = e.filename or "a file of the run"
            return (f"cannot write {where}: {e.strerror} (results written before are kept; "
                    "free space or choose another dir, e.g. hydra.run.dir=...)")
    return None


def _check_values(resolved: Mapping) -> None:
    """Refuse a ``seed`` that is not a whole number and any number that is not finite (``inf``,
    ``nan``: JSON records hold them as null, and the run could never be resumed)."""
    seed = resolved.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError("seed", f"expected a whole number, got {seed!r}")

    def walk(node, path):
        if isinstance(node, Mapping):
            for k, v in node.items():
                walk(v, f"{path}.{k}" if path else str(k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}[{i}]")
        elif isinstance(node, float) and not math.isfinite(node):
            raise ConfigError(path, f"expected a finite number, got {node}")

    walk({k: v for k, v in resolved.items() if k != "hydra"}, "")


def numba_cache_is_cold() -> bool:
    """True when no compiled numba kernel of the package is cached yet (a fresh clone or a new
    Python): the first run then compiles them, which takes about half a minute."""
    package = Path(__file__).resolve().parent
    return next(package.glob("*/__pycache__/*.nbi"), None) is None


def run_from_config(cfg: DictConfig):
    """Instantiate ``cfg.runner`` (which pulls in the components it names) and run it; return its
    result (or the ``objective`` key of it, :func:`objective_of`).

    A user error (bad config value, missing checkpoint, corrupt file) prints one line and exits
    with status 2. In a multirun a failing job records its error in its own directory and the
    sweep goes on.
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from hydra.utils import instantiate

    # a log file on a full disk must not print a traceback per message over the one-line error
    logging.raiseExceptions = False
    multirun = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    if multirun:  # this sweep's own record of its jobs (polo.sweep_jobs)
        from polo import sweep_jobs

        hc = HydraConfig.get()
        job = (hc.sweep.dir, hc.runtime.output_dir, hc.job.num)
        sweep_jobs.record(*job, "started")
    try:
        missing = sorted(k for k in OmegaConf.missing_keys(cfg) if not k.startswith("hydra."))
        if missing:
            raise ConfigError(missing[0], f"has no value; set it on the command line "
                                          f"({missing[0]}=...)")
        resolved = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
        _check_values(resolved)
        if numba_cache_is_cold():
            log.info("first run of this checkout: numba compiles its kernels (about 30 s, once; "
                     "cached in polo/*/__pycache__)")
        runner = instantiate(cfg.runner, _convert_="partial")
        if hasattr(runner, "config"):
            runner.config = resolved  # record the resolved config with the results
        result = objective_of(runner.run(), cfg.get("objective"))
        if multirun:
            sweep_jobs.record(*job, "ok")
        return result
    except Exception as exc:  # noqa: BLE001 - turned into one line or re-raised
        user = _user_error(exc)
        if user is None and isinstance(_root(exc), MemoryError):
            user = PoloError(f"out of memory: {_root(exc)} (lower the sizes in the config, "
                             "e.g. mapper.extent_x / mapper.resolution or data.batch_size)")
        if multirun:
            # the error goes into the job's run dir unless another process holds that dir
            if not isinstance(user, RunDirBusy):
                try:
                    out = Path(HydraConfig.get().runtime.output_dir)
                    out.mkdir(parents=True, exist_ok=True)
                    write_text_atomic(out / "error.txt", traceback.format_exc())
                except OSError as err:  # a full disk: the log and the job's status still say it
                    log.warning("cannot write error.txt: %s", os_error_line(err) or err)
            sweep_jobs.record(*job, "failed", str(user or exc))
            log.error("job failed: %s", user or exc)
            return None
        if user is not None:
            print(f"error: {user}", file=sys.stderr)
            sys.exit(2)
        raise


CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose(overrides=(), *, hydra_config: bool = False):
    """The project's config (``conf/config.yaml``) composed with ``overrides`` outside
    ``run.py``, the resolvers registered."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_resolvers()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides),
                             return_hydra_config=hydra_config)


def compose_with_runtime(overrides=(), output_dir: str | Path = "outputs/adhoc"):
    """:func:`compose` with Hydra's runtime set up (``output_dir``), so that nodes using
    ``${hydra:...}`` resolve and instantiate as in a run."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    cfg = compose(overrides, hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir)
    HydraConfig.instance().set_config(cfg)
    return cfg


# -- components from config nodes, picklable for worker processes (runner=train_rl) -----------
def plain_config(node: Any) -> Any:
    """A Hydra config node as a resolved plain container (picklable for worker processes)."""
    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def is_component_config(node: Any) -> bool:
    return isinstance(node, Mapping) and "_target_" in node


def instantiate_node(node: Any, *, partial: bool = False) -> Any:
    """The component a Hydra config node (``_target_``) describes, or with ``partial`` a
    zero-argument factory of it (a ``functools.partial`` of plain data: it pickles, for worker
    processes); anything else is returned as it is."""
    node = plain_config(node)
    if not is_component_config(node):
        return node
    from hydra.utils import instantiate

    return instantiate(node, _partial_=partial, _convert_="partial")


def env_components(sim: Any, detector: Any) -> dict:
    """:class:`polo.rl.env.ObjectNavEnv`'s component keywords: ``make_sim`` / ``make_detector``
    factories from configs (each environment builds its own), or ``sim`` / ``detector`` objects as
    given."""
    out = {}
    for name, node in (("sim", plain_config(sim)), ("detector", plain_config(detector))):
        if is_component_config(node):
            out[f"make_{name}"] = instantiate_node(node, partial=True)
        else:
            out[name] = node
    return out
