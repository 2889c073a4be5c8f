"""What the RL baseline's training (``runner=train_rl``) is made of: PPO's hyperparameters, the
run's settings, picklable factories of the configured simulator and detector for worker
processes, checkpoints and the evaluation of a policy on fixed episodes.
:class:`polo.rl.trainer.RLTrainer` puts them together with stable-baselines3's RecurrentPPO and
behaviour cloning (:mod:`polo.rl.bc`)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from polo.errors import ConfigError, build_params, check_choice, check_int, check_range
from polo.rl.env import EnvParams

CHECKPOINT_RE = re.compile(r"^ppo_(\d+)\.zip$")
# keys of runner.bc: the BCParams fields plus the demonstrations directory
BC_KEYS = ("demos_dir", "epochs", "learning_rate", "batch_episodes", "seq_len", "stop_weight",
           "val_fraction", "failed", "failed_weight", "max_grad_norm")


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


@dataclass
class TrainParams:
    """The settings of one training run (``runner.<field>``), checked and normalised here.

    ``bc`` arrives as the plain ``runner.bc`` mapping (or None) and becomes its
    :class:`polo.rl.bc.BCParams` (None without ``demos_dir``), the directory in ``demos_dir``.
    The meaning of every field: :class:`runners.train_rl.TrainRLRunner`.
    """

    env: EnvParams
    ppo: PPOParams
    total_timesteps: int
    n_envs: int
    vec_env: str
    start_method: str
    init_stop_bias: float
    algo: str
    lstm_hidden_size: int
    bc: Any
    critic_warmup_steps: int
    stop_threshold: float | None
    eval_split: str
    eval_episodes: int
    eval_every: int
    checkpoint_every: int
    keep_checkpoints: int
    max_wall_s: float | None
    torch_threads: int
    resume: bool
    progress: bool
    seed: int
    device: str
    demos_dir: str | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        check_int("runner.total_timesteps", self.total_timesteps, 0)
        check_int("runner.n_envs", self.n_envs, 1)
        check_choice("runner.vec_env", self.vec_env, ("subproc", "dummy"))
        check_choice("runner.start_method", self.start_method, ("forkserver", "spawn", "fork"))
        if self.ppo.batch_size > self.ppo.n_steps * self.n_envs:
            raise ConfigError("runner.batch_size", f"{self.ppo.batch_size} exceeds n_steps * "
                              f"n_envs = {self.ppo.n_steps * self.n_envs}")
        check_range("runner.init_stop_bias", self.init_stop_bias, -20, 20)
        from polo.rl.bc import BCParams
        from polo.rl.policy import ALGORITHMS

        check_choice("runner.algo", self.algo, ALGORITHMS)
        check_int("runner.lstm_hidden_size", self.lstm_hidden_size, 1)
        bc = dict(self.bc or {})
        unknown = sorted(set(bc) - set(BC_KEYS))
        if unknown:
            raise ConfigError(f"runner.bc.{unknown[0]}", f"unknown key; runner.bc takes {BC_KEYS}")
        self.demos_dir = bc.pop("demos_dir", None)
        self.bc = build_params(BCParams, bc, "runner.bc") if self.demos_dir else None
        if self.demos_dir and self.algo != "recurrent_ppo":
            raise ConfigError("runner.bc.demos_dir", "behaviour cloning needs runner.algo="
                              "recurrent_ppo")
        check_int("runner.critic_warmup_steps", self.critic_warmup_steps, 0)
        if self.stop_threshold is not None:
            check_range("runner.stop_threshold", self.stop_threshold, 0, 1, lo_open=True)
        self.stop_threshold = None if self.stop_threshold is None else float(self.stop_threshold)
        check_choice("runner.eval_split", self.eval_split, ("train", "val", "test"))
        check_int("runner.eval_episodes", self.eval_episodes, 0)
        check_int("runner.eval_every", self.eval_every, 1)
        check_int("runner.checkpoint_every", self.checkpoint_every, 1)
        check_int("runner.keep_checkpoints", self.keep_checkpoints, 1)
        if self.max_wall_s is not None:
            check_range("runner.max_wall_s", self.max_wall_s, 0, lo_open=True)
        check_int("runner.torch_threads", self.torch_threads, 1)
        for name in ("total_timesteps", "n_envs", "lstm_hidden_size", "critic_warmup_steps",
                     "eval_episodes", "eval_every", "checkpoint_every", "keep_checkpoints",
                     "seed", "torch_threads"):
            setattr(self, name, int(getattr(self, name)))
        self.init_stop_bias = float(self.init_stop_bias)
        self.max_wall_s = None if self.max_wall_s is None else float(self.max_wall_s)
        self.resume, self.progress = bool(self.resume), bool(self.progress)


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
