"""The PPO training loop's callback (``runner=train_rl``): checkpoints, the critic warm-up, the
per-rollout training log with its evaluations, the wall-time budget and the progress bar.
Imports stable-baselines3: import it where training starts."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from polo.rl.heads import freeze_actor, mask_stop

log = logging.getLogger(__name__)

# PPO's update losses copied from SB3's logger into each rollout's row (as train/<key>)
UPDATE_KEYS = ("value_loss", "policy_gradient_loss", "entropy_loss", "approx_kl",
               "explained_variance", "clip_fraction")


def rollout_metrics(model, wall_s: float, *, env_steps_offset: int,
                    critic_warmup_steps: int) -> dict:
    """Episode statistics over the last 100 episodes, plus PPO's latest update losses; the
    row's ``env_steps`` count ``env_steps_offset`` (the demonstrations' steps) first."""
    eps = list(model.ep_info_buffer)

    def mean(key):
        vals = [float(e[key]) for e in eps if key in e]
        return float(np.mean(vals)) if vals else None

    row = {
        "phase": "ppo",
        "timesteps": int(model.num_timesteps),
        "env_steps": env_steps_offset + int(model.num_timesteps),
        "critic_warmup_steps": critic_warmup_steps,
        "actor_frozen": bool(getattr(model, "_polo_actor_frozen", False)),
        "wall_s": round(wall_s, 2),
        "train/ep_rew_mean": mean("r"),
        "train/ep_len_mean": mean("l"),
        "train/success": mean("success"),
        "train/episodes_window": len(eps),
    }
    for key in UPDATE_KEYS:
        v = model.logger.name_to_value.get(f"train/{key}")
        if v is not None and math.isfinite(float(v)):
            row[f"train/{key}"] = float(v)
    return row


class TrainCallback(BaseCallback):
    """Checkpoints, the per-rollout training log, the critic warm-up and the progress bar.

    Args:
        total_timesteps: the run's PPO timesteps (the bar's total); start_steps: those done
            before this ``learn`` (resumed from).
        checkpoint_every, eval_every: timesteps between checkpoints / evaluations.
        critic_warmup_steps: the actor stays frozen up to these timesteps.
        mask_stop: mask the STOP logit while PPO runs (``ppo_stop="bc"``).
        max_wall_s: stop once ``t_start`` is this long ago (None = no limit).
        t_start: when the command started (``time.time()``); wall_offset: the wall time of the
            training resumed from, added to every row's ``wall_s``.
        env_steps_offset: the demonstrations' environment steps (rows' ``env_steps``).
        progress: show the tqdm bar.
        save_checkpoint: ``save_checkpoint(model)`` writes a checkpoint.
        evaluate: ``evaluate(model) -> dict`` of ``eval/*`` values merged into the row (None =
            no evaluations).
        record: ``record(row)`` stores one rollout's row.
    """

    def __init__(self, *, total_timesteps: int, start_steps: int, checkpoint_every: int,
                 eval_every: int, critic_warmup_steps: int, mask_stop: bool,
                 max_wall_s: float | None, t_start: float, wall_offset: float,
                 env_steps_offset: int, progress: bool, save_checkpoint: Callable,
                 evaluate: Callable | None, record: Callable[[dict], None]):
        super().__init__()
        self.bar = None
        self.total_timesteps, self.start_steps = total_timesteps, start_steps
        self.checkpoint_every, self.eval_every = checkpoint_every, eval_every
        self.critic_warmup_steps, self.mask_stop = critic_warmup_steps, mask_stop
        self.max_wall_s, self.t_start, self.wall_offset = max_wall_s, t_start, wall_offset
        self.env_steps_offset, self.progress = env_steps_offset, progress
        self.save_checkpoint, self.evaluate, self.record = save_checkpoint, evaluate, record
        self.next_ckpt = (start_steps // checkpoint_every + 1) * checkpoint_every
        self.next_eval = (start_steps // eval_every + 1) * eval_every

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        freeze_actor(self.model, self.model.num_timesteps < self.critic_warmup_steps)
        if self.mask_stop:
            mask_stop(self.model, True)
        self.bar = tqdm(
            total=self.total_timesteps,
            initial=self.start_steps,
            unit="step",
            desc="train_rl",
            disable=not self.progress,
            dynamic_ncols=True,
        )

    def _on_step(self) -> bool:
        n = self.model.num_timesteps
        if self.bar is not None:
            self.bar.update(n - self.bar.n)
        if n >= self.next_ckpt:
            self.save_checkpoint(self.model)
            self.next_ckpt = (n // self.checkpoint_every + 1) * self.checkpoint_every
        if self.max_wall_s is not None and time.time() - self.t_start > self.max_wall_s:
            log.info(
                "train_rl: wall-time budget of %.0f s reached at %d timesteps",
                self.max_wall_s,
                n,
            )
            return False
        return True

    def _on_rollout_end(self) -> None:
        n = self.model.num_timesteps
        freeze_actor(self.model, n <= self.critic_warmup_steps)
        row = rollout_metrics(self.model, self.wall_offset + time.time() - self.t_start,
                              env_steps_offset=self.env_steps_offset,
                              critic_warmup_steps=self.critic_warmup_steps)
        if self.evaluate is not None and n >= self.next_eval:
            row.update(self.evaluate(self.model))
            self.next_eval = (n // self.eval_every + 1) * self.eval_every
        self.record(row)
        if self.bar is not None and row.get("train/ep_rew_mean") is not None:
            self.bar.set_postfix(
                rew=f"{row['train/ep_rew_mean']:.2f}", success=f"{row['train/success']:.2f}"
            )

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
