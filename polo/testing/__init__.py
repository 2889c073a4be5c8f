"""What tests, benchmarks and notebooks build on; no runtime module imports this package.

This module composes the project's real Hydra config outside ``run.py``. The YAML under ``conf/``
owns every value it sets, so code outside a Hydra run builds components from it as well:
``make("mapper")`` is the mapper of a plain run, ``make("agent.scorer", ["agent=polo_r"],
num_candidates=20)`` the POLo-R scorer with one value replaced.

Synthetic fixtures, none of which needs the simulator:

* :mod:`polo.testing.scenes`: analytic box scenes rendered through the camera model
  (``BoxScene``, ``room_scene``), for perception and mapping.
* :mod:`polo.testing.grids`: scoring grids of a plausible house (``synthetic_house_grid``).
* :mod:`polo.testing.episode`: a small episode (house, ground truth, per-step percepts) for the
  recorder.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from polo.config import CONF_DIR as CONF_DIR  # re-exported: tests import it from here


def _compose(overrides: Sequence[str], *, hydra_config: bool) -> DictConfig:
    from polo.config import compose

    return compose(overrides, hydra_config=hydra_config)


def compose_config(overrides=(), output_dir: str | Path | None = None) -> DictConfig:
    """The composed config for ``overrides``, with Hydra's runtime set up so that nodes using
    ``${hydra:...}`` (e.g. ``output_dir``) instantiate; ``output_dir`` defaults to a dummy."""
    from polo.config import compose_with_runtime

    return compose_with_runtime(overrides, output_dir or "outputs/adhoc")



def eval_runner(run_dir: str | Path, overrides: Sequence[str] = ()):
    """The runner of the composed config for ``overrides`` (``runner=eval`` unless they name
    another), instantiated as ``run.py`` does, writing into ``run_dir``."""
    from hydra.utils import instantiate

    cfg = compose_config(list(overrides), run_dir)
    runner = instantiate(cfg.runner, _convert_="partial")
    runner.config = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    return runner


def run_records(run_dir: str | Path) -> list[dict]:
    """The records of ``<run_dir>/episodes.jsonl``, in file order."""
    import json

    text = (Path(run_dir) / "episodes.jsonl").read_text()
    return [json.loads(x) for x in text.splitlines()]

@functools.cache
def _resolved(node: str, overrides: tuple[str, ...]):
    from hydra.core.hydra_config import HydraConfig

    before = HydraConfig.instance().cfg  # leave the caller's Hydra runtime as it was
    try:
        cfg = compose_config(overrides)
        if OmegaConf.select(cfg, node, default=None) is None:
            raise KeyError(f"the config composed for {list(overrides)} has no node {node!r}")
        return OmegaConf.to_container(OmegaConf.select(cfg, node), resolve=True)
    finally:
        HydraConfig.instance().cfg = before


def config_node(node: str, overrides=()):
    """The resolved node ``node`` (dotted path, e.g. ``"agent.scorer"``) of the config composed
    for ``overrides``, as plain containers (a fresh copy; compositions are cached)."""
    return copy.deepcopy(_resolved(node, tuple(overrides)))


def make(node: str, overrides=(), **kwargs):
    """Instantiate ``node`` of the config composed for ``overrides`` as a Hydra run does, with
    ``kwargs`` replacing whole values of its keys (objects allowed). The target is called
    directly, so its errors (``ConfigError`` ...) arrive unwrapped."""
    from hydra.utils import get_object, instantiate

    cfg = config_node(node, overrides)
    if not isinstance(cfg, dict) or "_target_" not in cfg:
        raise ValueError(f"config node {node!r} has no _target_")
    target = get_object(cfg.pop("_target_"))
    recursive = cfg.pop("_recursive_", True)
    cfg.pop("_convert_", None)
    params = {k: instantiate(v, _convert_="partial")
              if recursive and isinstance(v, (dict, list)) else v
              for k, v in cfg.items() if k not in kwargs}
    return target(**params, **kwargs)


def system_kwargs(overrides=()) -> dict:
    """The optimiser and loss keywords ``runner=train`` gives :class:`PoloNetSystem` (all but
    ``net``, ``model_kwargs``, ``label_scale``; ``total_steps`` 0: no decay)."""
    from dataclasses import fields

    from polo.learning.system import LossParams

    runner = config_node("runner", ["runner=train", *overrides])
    keys = ["lr", "weight_decay", "warmup_steps", *(f.name for f in fields(LossParams))]
    return {**{k: runner[k] for k in keys}, "total_steps": 0}


def env_params(**overrides) -> dict:
    """:class:`polo.rl.env.EnvParams` as ``runner=train_rl`` sets them, some replaced."""
    from dataclasses import fields

    from polo.rl.env import EnvParams

    runner = config_node("runner", ["runner=train_rl"])
    return {**{f.name: runner[f.name] for f in fields(EnvParams)}, **overrides}


def make_sim(overrides: Sequence[str] = (), **kwargs: Any) -> Any:
    """The simulator ``cfg.sim`` of the composed config for ``overrides`` (command-line style,
    e.g. ``["sim.min_rooms=3"]``), with ``kwargs`` replacing its keys as constructor arguments
    (e.g. ``backend="raycast"``, ``camera=camera(width=8, height=6)``)."""
    return make("sim", overrides, **kwargs)


def camera(**kwargs: Any) -> Any:
    """The robot camera ``sim.camera`` of the default config, with ``kwargs`` replacing fields
    (e.g. ``camera(width=8, height=6)``)."""
    return make("sim.camera", **kwargs)
