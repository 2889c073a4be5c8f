"""Compose the project's real Hydra config outside ``run.py`` (tests, benchmarks, notebooks)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, open_dict

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def _compose(overrides: Sequence[str], *, hydra_config: bool) -> DictConfig:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from polo.config import register_resolvers

    register_resolvers()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(
            config_name="config", overrides=list(overrides), return_hydra_config=hydra_config
        )


def compose_config(overrides=(), output_dir: str | Path | None = None) -> DictConfig:
    """The composed config for ``overrides``, with Hydra's runtime set up so that nodes using
    ``${hydra:...}`` (e.g. ``output_dir``) instantiate; ``output_dir`` defaults to a dummy."""
    from hydra.core.hydra_config import HydraConfig

    cfg = _compose(overrides, hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir or "outputs/adhoc")
    HydraConfig.instance().set_config(cfg)
    return cfg


def make_sim(overrides: Sequence[str] = (), **kwargs: Any) -> Any:
    """The simulator ``cfg.sim`` of the composed config for ``overrides`` (command-line style,
    e.g. ``["sim.min_rooms=3"]``), with ``kwargs`` replacing its keys as constructor arguments
    (e.g. ``backend="raycast"``, ``camera=CameraSpec(width=8, height=6)``). Hydra's runtime is
    left as it was."""
    from hydra.utils import instantiate

    build = instantiate(_compose(overrides, hydra_config=False).sim, _partial_=True)
    return build(**kwargs)
