"""What the RL baseline's training (``runner=train_rl``) is made of: PPO's hyperparameters,
picklable factories of the configured simulator and detector for worker processes, checkpoints
and the evaluation of a policy on fixed episodes. The runner wires them with stable-baselines3's
RecurrentPPO and behaviour cloning (:mod:`polo.rl.bc`)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from polo.errors import check_int, check_range

CHECKPOINT_RE = re.compile(r"^ppo_(\d+)\.zip$")


@dataclass(frozen=True)
class PPOParams:
    """PPO's hyperparameters under stable-baselines3's names (``PPO(**asdict(params))``);
    ``runner=train_rl`` sets every field."""

    learning_rate: float
    n_steps: int
    batch_size: int
    n_epochs: int
    gamma: float
    gae_lambda: float
    clip_range: float
    ent_coef: float
    vf_coef: float
    max_grad_norm: float

    def __post_init__(self) -> None:
        for name, lo in (("n_steps", 2), ("batch_size", 2), ("n_epochs", 1)):
            object.__setattr__(self, name, check_int(f"runner.{name}", getattr(self, name), lo))
        for name, lo, hi, lo_open in (("learning_rate", 0, None, True), ("gamma", 0, 1, False),
                                      ("gae_lambda", 0, 1, False), ("clip_range", 0, None, True),
                                      ("ent_coef", 0, None, False), ("vf_coef", 0, None, False),
                                      ("max_grad_norm", 0, None, True)):
            check_range(f"runner.{name}", getattr(self, name), lo, hi, lo_open=lo_open)
            object.__setattr__(self, name, float(getattr(self, name)))


class EnvFactory:
    """Picklable constructor of one monitored :class:`ObjectNavEnv` (run inside each worker).

    Args:
        env_kwargs: :class:`ObjectNavEnv`'s keywords, its components among them
            (:func:`env_components`).
        torch_threads: torch threads of the worker.
    """

    def __init__(self, env_kwargs: dict, torch_threads: int = 1):
        self.env_kwargs = env_kwargs
        self.torch_threads = torch_threads

    def __call__(self):
        import torch
        from stable_baselines3.common.monitor import Monitor

        from polo.rl.env import ObjectNavEnv

        torch.set_num_threads(self.torch_threads)
        env = ObjectNavEnv(**self.env_kwargs)
        return Monitor(env, info_keywords=("success",))


def latest_checkpoint(directory: Path) -> tuple[int, Path] | None:
    """The (timesteps, path) of the newest ``ppo_<timesteps>.zip`` in ``directory``."""
    best = None
    if directory.is_dir():
        for p in directory.iterdir():
            m = CHECKPOINT_RE.match(p.name)
            if m and (best is None or int(m.group(1)) > best[0]):
                best = (int(m.group(1)), p)
    return best


def evaluate_policy(model, env, episodes: list, *, seed: int, deterministic: bool = False,
                    stop_threshold: float | None = None) -> dict:
    """Run ``model`` (recurrent or not) on the given :class:`EpisodeSpec` s of ``env`` (an
    :class:`ObjectNavEnv`), acting as ``agent=rl`` does (:class:`polo.rl.policy.PolicyActor`,
    actions sampled with a per-episode seed unless ``deterministic``); success rate, mean reward
    and mean length."""
    from polo.rl.policy import PolicyActor

    actor = PolicyActor(model, deterministic=deterministic, stop_threshold=stop_threshold)
    succ, rew, length = [], [], []
    env.reset(seed=seed)
    for i, ep in enumerate(episodes):
        actor.reset(seed + i)
        obs, _ = env.reset(options={"episode": ep})
        total, done, n, info = 0.0, False, 0, {}
        while not done:
            obs, r, term, trunc, info = env.step(actor.act(obs))
            total += r
            n += 1
            done = term or trunc
        succ.append(bool(info.get("success")))
        rew.append(total)
        length.append(n)
    return {"eval/success": float(np.mean(succ)), "eval/reward": float(np.mean(rew)),
            "eval/ep_len": float(np.mean(length)), "eval/episodes": len(episodes)}
