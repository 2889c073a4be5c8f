"""What PPO's phases do to the policy's heads (``runner=train_rl``): the actor frozen while the
critic warms up, the STOP logit masked while PPO runs with ``ppo_stop="bc"``, and the policy
saved with STOP unmasked."""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path

from polo.results import atomic_path

log = logging.getLogger(__name__)

STOP_MASK_LOGIT = 50.0  # ppo_stop="bc": STOP's logit is lowered by this while PPO runs


def freeze_actor(model, frozen: bool) -> None:
    """Freeze (or release) the actor's parameters: PPO then trains the critic alone."""
    if not hasattr(model.policy, "lstm_actor") or \
            getattr(model, "_polo_actor_frozen", False) == frozen:
        return
    from polo.rl.bc import actor_parameters

    for p in actor_parameters(model.policy):
        p.requires_grad_(not frozen)
    model._polo_actor_frozen = frozen
    log.info("train_rl: actor %s at %d timesteps", "frozen (critic warm-up)" if frozen
             else "released", model.num_timesteps)


def mask_stop(model, masked: bool) -> None:
    """Push the STOP logit down by ``STOP_MASK_LOGIT`` (rollouts and PPO updates: STOP is never
    sampled and gets no gradient) or restore it (evaluations, saved files); no-op when it is
    already so."""
    if getattr(model, "_polo_stop_masked", False) == masked:
        return
    import torch

    from polo.types import Action

    with torch.no_grad():
        bias = model.policy.action_net.bias
        bias[int(Action.STOP)] += -STOP_MASK_LOGIT if masked else STOP_MASK_LOGIT
    model._polo_stop_masked = masked


@contextlib.contextmanager
def stop_unmasked(model):
    """The STOP logit unmasked for the block (saving, evaluating), then as it was."""
    masked = bool(getattr(model, "_polo_stop_masked", False))
    mask_stop(model, False)
    try:
        yield
    finally:
        mask_stop(model, masked)


def save_model(model, path: Path) -> None:
    """``model.save`` to ``path`` atomically, with the STOP logit unmasked."""
    with stop_unmasked(model), atomic_path(path, ".zip") as tmp:
        model.save(tmp)
