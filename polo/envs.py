"""Gymnasium's entry to the project: ``gym.make("polo/ObjectNav-v0")`` (registered by
``import polo``) builds :class:`polo.rl.env.ObjectNavEnv` from the project's config. The env
itself (``polo/rl``) knows nothing of Hydra; this module fills in what it is not given."""

from __future__ import annotations

from typing import Any


def make_env(**kwargs: Any):
    """``gym.make("polo/ObjectNav-v0", **kwargs)``: :class:`ObjectNavEnv` with every argument
    optional. Without ``sim`` / ``make_sim`` (``detector`` / ``make_detector``) it builds the
    project's default ones (``conf/``: ``sim``, ``detector``); the episode pool and reward fields
    it is not given are ``runner=train_rl``'s; and without ``obs_spec`` it observes as the shipped
    policy does, so ``RecurrentPPO.load("polo/assets/rl/policy.zip").predict`` takes its
    observations."""
    from dataclasses import fields

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from polo.config import compose
    from polo.rl.env import EnvParams, ObjectNavEnv, shipped_obs_spec

    cfg = compose(["runner=train_rl"])
    if "sim" not in kwargs and "make_sim" not in kwargs:
        kwargs["sim"] = instantiate(cfg.sim, _convert_="partial")
    if "detector" not in kwargs and "make_detector" not in kwargs:
        kwargs["detector"] = instantiate(cfg.detector, _convert_="partial")
    for f in fields(EnvParams):
        kwargs.setdefault(f.name, OmegaConf.select(cfg.runner, f.name))
    kwargs.setdefault("obs_spec", shipped_obs_spec())
    return ObjectNavEnv(**kwargs)
