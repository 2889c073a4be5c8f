"""``runner=train_rl``: train the RL baseline with PPO (stable-baselines3) on ``polo/ObjectNav-v0``.

    nice -n 10 python run.py runner=train_rl runner.total_timesteps=100000

Every worker process builds its own simulator and detector (the evaluation components,
``sim=...`` / ``detector=...`` apply): the runner turns their configs into picklable factories
(``hydra.utils.instantiate(node, _partial_=True)``) that the environment calls in the worker, so
MuJoCo and EGL contexts never cross process boundaries. The run directory receives
``checkpoints/ppo_<timesteps>.zip`` every ``checkpoint_every`` timesteps, ``train_log.jsonl``
(one row per rollout), ``policy.zip`` (the final policy, what ``agent=rl agent.policy_path=...``
loads), ``training_curve.png`` and ``train_summary.json``. Re-running the same command resumes
from the latest checkpoint.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from polo.errors import ConfigError, build_params, check_choice, check_int, check_range
from polo.rl.env import EnvParams
from polo.rl.obs import ObsSpec

log = logging.getLogger(__name__)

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


def _plain(node: Any) -> Any:
    """A Hydra config node as a resolved plain container (picklable for worker processes)."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(node, (DictConfig, ListConfig)):
            return OmegaConf.to_container(node, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    return node


def _is_config(node: Any) -> bool:
    return isinstance(node, Mapping) and "_target_" in node


def instantiate_node(node: Any, *, partial: bool = False) -> Any:
    """The component a Hydra config node (``_target_``) describes, or with ``partial`` a
    zero-argument factory of it (a ``functools.partial`` of plain data: it pickles, for worker
    processes); anything else is returned as it is."""
    node = _plain(node)
    if not _is_config(node):
        return node
    from hydra.utils import instantiate

    return instantiate(node, _partial_=partial, _convert_="partial")


def env_components(sim: Any, detector: Any) -> dict:
    """:class:`ObjectNavEnv`'s component keywords: ``make_sim`` / ``make_detector`` factories
    from configs (each environment builds its own), or ``sim`` / ``detector`` objects as given."""
    out = {}
    for name, node in (("sim", _plain(sim)), ("detector", _plain(detector))):
        if _is_config(node):
            out[f"make_{name}"] = instantiate_node(node, partial=True)
        else:
            out[name] = node
    return out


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


def read_train_log(path: Path) -> list[dict]:
    rows = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue  # a torn last line after a crash
    return rows


def plot_training_curve(log_path: str | Path, out_path: str | Path, title: str = "") -> None:
    """Mean episode reward and success rate (last 100 episodes) against timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_train_log(Path(log_path)) if r.get("train/ep_rew_mean") is not None]
    fig, ax1 = plt.subplots(figsize=(6.4, 3.6), dpi=120)
    if rows:
        t = [r["timesteps"] for r in rows]
        ax1.plot(
            t, [r["train/ep_rew_mean"] for r in rows], color="tab:blue", label="episode reward"
        )
        ax2 = ax1.twinx()
        ax2.plot(
            t, [100 * r["train/success"] for r in rows], color="tab:orange", label="success (%)"
        )
        ax2.set_ylabel("success (%)", color="tab:orange")
        ax2.set_ylim(0, max(5.0, 110 * max(r["train/success"] or 0.0 for r in rows)))
    ax1.set_xlabel("timesteps")
    ax1.set_ylabel("mean episode reward (last 100)", color="tab:blue")
    ax1.set_title(title or "PPO on polo/ObjectNav-v0")
    ax1.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_path)
    plt.close(fig)


def _make_callback(runner: TrainRLRunner, start_steps: int, t_start: float, wall_offset: float):
    from stable_baselines3.common.callbacks import BaseCallback

    class _Callback(BaseCallback):
        """Checkpoints, the per-rollout training log, the logger node and the progress bar."""

        def __init__(self):
            super().__init__()
            self.bar = None
            self.next_ckpt = (start_steps // runner.checkpoint_every + 1) * runner.checkpoint_every

        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=runner.total_timesteps,
                initial=start_steps,
                unit="step",
                desc="train_rl",
                disable=not runner.progress,
                dynamic_ncols=True,
            )

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if self.bar is not None:
                self.bar.update(n - self.bar.n)
            if n >= self.next_ckpt:
                runner.save_checkpoint(self.model)
                self.next_ckpt = (n // runner.checkpoint_every + 1) * runner.checkpoint_every
            if runner.max_wall_s is not None and time.time() - t_start > runner.max_wall_s:
                log.info(
                    "train_rl: wall-time budget of %.0f s reached at %d timesteps",
                    runner.max_wall_s,
                    n,
                )
                return False
            return True

        def _on_rollout_end(self) -> None:
            row = runner.rollout_metrics(self.model, wall_offset + time.time() - t_start)
            runner.append_log(row)
            if self.bar is not None and row.get("train/ep_rew_mean") is not None:
                self.bar.set_postfix(
                    rew=f"{row['train/ep_rew_mean']:.2f}", success=f"{row['train/success']:.2f}"
                )

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.close()

    return _Callback()


class TrainRLRunner:
    """PPO training of the end-to-end RL baseline.

    Args:
        sim, detector: Hydra configs of the simulator and detector (made into factories: each
            worker builds its own), or instantiated objects (only with ``n_envs=1``, in-process).
        output_dir: the run directory (checkpoints, logs, the final ``policy.zip``).
        total_timesteps: environment steps to train for, over all workers.
        n_envs: parallel environments; ``vec_env`` "subproc" runs each in its own process
            (``start_method`` forkserver/spawn/fork), "dummy" runs them in this process.
        obs_width, obs_height: size of the downsampled depth / goal-mask images.
        init_stop_bias: added to the initial STOP logit; with a uniform initial policy a quarter
            of all actions would end the episode, and the agent would hardly ever move far
            enough to learn from the geodesic reward.
        resume: continue from the newest checkpoint in ``output_dir`` (False refuses a directory
            that already holds checkpoints, so no run overwrites another).
        checkpoint_every: timesteps between checkpoints; ``keep_checkpoints`` newest are kept.
        max_wall_s: stop early (and save) once training has run this long; None = no limit.
        logger: experiment logger node (or None); receives ``train/*`` metrics per rollout.
        progress: tqdm progress bar.
        seed: seeds PPO, the environments' episode order and the detector noise.
        device: torch device of the PPO update; torch_threads: threads per process.
        config: the resolved run config (set by ``run.py``), stored in ``train_config.json``.
        params: the environment's episode pool and reward (every field of
            :class:`polo.rl.env.EnvParams`) and PPO's hyperparameters (every field of
            :class:`PPOParams`), each checked once by its dataclass.
    """

    def __init__(
        self,
        *,
        sim: Any,
        detector: Any,
        output_dir: str,
        total_timesteps: int,
        n_envs: int,
        vec_env: str,
        start_method: str,
        obs_width: int,
        obs_height: int,
        init_stop_bias: float,
        resume: bool,
        checkpoint_every: int,
        keep_checkpoints: int,
        max_wall_s: float | None,
        logger: Any,
        progress: bool,
        seed: int,
        device: str,
        torch_threads: int,
        config: dict | None = None,
        **params: Any,
    ):
        env = {k: params.pop(k) for k in [f.name for f in fields(EnvParams)] if k in params}
        self.env_params = build_params(EnvParams, env, "runner")
        self.ppo = build_params(PPOParams, params, "runner")
        check_int("runner.total_timesteps", total_timesteps, 1)
        check_int("runner.n_envs", n_envs, 1)
        check_choice("runner.vec_env", vec_env, ("subproc", "dummy"))
        check_choice("runner.start_method", start_method, ("forkserver", "spawn", "fork"))
        if self.ppo.batch_size > self.ppo.n_steps * n_envs:
            raise ConfigError("runner.batch_size", f"{self.ppo.batch_size} exceeds n_steps * "
                              f"n_envs = {self.ppo.n_steps * n_envs}")
        check_range("runner.init_stop_bias", init_stop_bias, -20, 20)
        check_int("runner.checkpoint_every", checkpoint_every, 1)
        check_int("runner.keep_checkpoints", keep_checkpoints, 1)
        if max_wall_s is not None:
            check_range("runner.max_wall_s", max_wall_s, 0, lo_open=True)
        check_int("runner.torch_threads", torch_threads, 1)

        self.sim, self.detector = _plain(sim), _plain(detector)
        for key, node in (("runner.sim", self.sim), ("runner.detector", self.detector)):
            if node is None:
                raise ConfigError(key, "is required")
            if not _is_config(node) and n_envs > 1:
                raise ConfigError(
                    key,
                    "n_envs > 1 needs the component's config (each worker "
                    "builds its own), not an instantiated object",
                )
        self.output_dir = Path(output_dir)
        self.total_timesteps, self.n_envs = int(total_timesteps), int(n_envs)
        self.vec_env, self.start_method = vec_env, start_method
        self.obs_spec = ObsSpec(width=int(obs_width), height=int(obs_height),
                                max_depth=self._max_depth(), max_steps=self.env_params.max_steps)
        self.init_stop_bias = float(init_stop_bias)
        self.resume = bool(resume)
        self.checkpoint_every, self.keep_checkpoints = int(checkpoint_every), int(keep_checkpoints)
        self.max_wall_s = None if max_wall_s is None else float(max_wall_s)
        self.logger = logger
        self.progress = bool(progress)
        self.seed, self.device, self.torch_threads = int(seed), device, int(torch_threads)
        self.config = config or {}

    # -- files -------------------------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> Path:
        return self.output_dir / "checkpoints"

    @property
    def policy_path(self) -> Path:
        return self.output_dir / "policy.zip"

    @property
    def log_path(self) -> Path:
        return self.output_dir / "train_log.jsonl"

    def save_checkpoint(self, model) -> Path:
        """Write ``checkpoints/ppo_<timesteps>.zip`` atomically; prune old ones."""
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        path = self.checkpoint_dir / f"ppo_{model.num_timesteps}.zip"
        tmp = path.with_suffix(".zip.tmp")
        model.save(tmp)
        os.replace(tmp, path)
        ckpts = sorted(
            (int(m.group(1)), p)
            for p in self.checkpoint_dir.iterdir()
            if (m := CHECKPOINT_RE.match(p.name))
        )
        for _, old in ckpts[: -self.keep_checkpoints]:
            old.unlink(missing_ok=True)
        return path

    def append_log(self, row: dict) -> None:
        with open(self.log_path, "a") as f:
            f.write(json.dumps(row) + "\n")
        if self.logger is not None:
            self.logger.log(
                {k: v for k, v in row.items() if k.startswith("train/") and v is not None},
                step=row["timesteps"],
            )

    @staticmethod
    def rollout_metrics(model, wall_s: float) -> dict:
        """Episode statistics over the last 100 episodes, plus PPO's latest update losses."""
        eps = list(model.ep_info_buffer)

        def mean(key):
            vals = [float(e[key]) for e in eps if key in e]
            return float(np.mean(vals)) if vals else None

        row = {
            "timesteps": int(model.num_timesteps),
            "wall_s": round(wall_s, 2),
            "train/ep_rew_mean": mean("r"),
            "train/ep_len_mean": mean("l"),
            "train/success": mean("success"),
            "train/episodes_window": len(eps),
        }
        for key in (
            "value_loss",
            "policy_gradient_loss",
            "entropy_loss",
            "approx_kl",
            "explained_variance",
            "clip_fraction",
        ):
            v = model.logger.name_to_value.get(f"train/{key}")
            if v is not None and math.isfinite(float(v)):
                row[f"train/{key}"] = float(v)
        return row

    # -- main --------------------------------------------------------------------------------
    def _make_vec_env(self, obs_spec):
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

        kwargs = {**asdict(self.env_params), "seed": self.seed, "obs_spec": obs_spec.to_dict(),
                  **env_components(self.sim, self.detector)}
        fns = [EnvFactory(kwargs, self.torch_threads) for _ in range(self.n_envs)]
        if self.vec_env == "subproc" and self.n_envs > 1:
            return SubprocVecEnv(fns, start_method=self.start_method)
        return DummyVecEnv(fns)

    def _max_depth(self) -> float:
        if _is_config(self.sim):
            cam = self.sim.get("camera") or {}
            return float(cam.get("max_depth", 10.0)) if isinstance(cam, Mapping) else 10.0
        return float(self.sim.camera.max_depth)

    def run(self) -> dict:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.logger import configure

        from polo.rl.policy import SPEC_ATTRIBUTE, load_policy, policy_kwargs
        from polo.types import Action

        torch.set_num_threads(self.torch_threads)
        self.output_dir.mkdir(parents=True, exist_ok=True)
        found = latest_checkpoint(self.checkpoint_dir)
        if found is not None and not self.resume:
            raise ConfigError(
                "runner.resume",
                f"{self.output_dir} already holds checkpoints; "
                "set runner.resume=true or choose another hydra.run.dir",
            )
        (self.output_dir / "train_config.json").write_text(
            json.dumps(self.config, indent=1, sort_keys=True, default=str)
        )
        self.logger = instantiate_node(self.logger)
        if self.logger is not None:
            self.logger.start(
                name=self.output_dir.name,
                config=self.config,
                output_dir=str(self.output_dir),
                group="train_rl",
            )
        obs_spec = self.obs_spec
        vec = self._make_vec_env(obs_spec)
        exit_code = 0
        model = None
        t0 = time.time()
        try:
            if found is not None:
                steps, ckpt = found
                log.info("train_rl: resuming from %s", ckpt)
                model, spec = load_policy(ckpt, device=self.device, env=vec)
                if spec != obs_spec:
                    raise ConfigError(
                        "runner.resume",
                        f"{ckpt} was trained with another "
                        "observation spec; choose another hydra.run.dir",
                    )
            else:
                model = PPO(
                    "MultiInputPolicy",
                    vec,
                    policy_kwargs=policy_kwargs(),
                    seed=self.seed,
                    device=self.device,
                    verbose=0,
                    **asdict(self.ppo),
                )
                setattr(model, SPEC_ATTRIBUTE, obs_spec.to_dict())
                with torch.no_grad():
                    model.policy.action_net.bias[int(Action.STOP)] += self.init_stop_bias
            model.set_logger(configure(None, []))
            start = int(model.num_timesteps)
            # rows logged after the checkpoint we resume from belong to lost progress
            rows = [r for r in read_train_log(self.log_path) if r["timesteps"] <= start]
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in rows))
            wall_offset = float(rows[-1]["wall_s"]) if rows else 0.0
            remaining = self.total_timesteps - start
            if remaining > 0:
                callback = _make_callback(self, start, t0, wall_offset)
                try:
                    model.learn(
                        total_timesteps=remaining,
                        callback=callback,
                        reset_num_timesteps=False,
                        log_interval=1,
                    )
                except KeyboardInterrupt:
                    self.save_checkpoint(model)  # resume picks up from here
                    raise
                self.save_checkpoint(model)
            tmp = self.policy_path.with_suffix(".zip.tmp")
            model.save(tmp)
            os.replace(tmp, self.policy_path)
            plot_training_curve(self.log_path, self.output_dir / "training_curve.png")
            rows = read_train_log(self.log_path)
            last = next((r for r in reversed(rows) if r.get("train/ep_rew_mean") is not None), {})
            summary = {
                "timesteps": int(model.num_timesteps),
                "wall_time_s": round(time.time() - t0, 1),
                "train_wall_time_s": rows[-1]["wall_s"] if rows else 0.0,
                "n_envs": self.n_envs,
                "ep_rew_mean": last.get("train/ep_rew_mean"),
                "ep_len_mean": last.get("train/ep_len_mean"),
                "success": last.get("train/success"),
                "policy_path": str(self.policy_path),
                "cores": os.cpu_count(),
            }
            (self.output_dir / "train_summary.json").write_text(json.dumps(summary, indent=1))
            return summary
        except BaseException:
            exit_code = 1
            raise
        finally:
            if exit_code and hasattr(vec, "processes"):
                for p in vec.processes:  # a worker may be mid-step: don't wait on its pipe
                    p.terminate()
                vec.closed = True
            else:
                vec.close()
            if self.logger is not None:
                self.logger.finish(exit_code)


__all__ = ["EnvFactory", "PPOParams", "TrainRLRunner", "env_components", "instantiate_node",
           "latest_checkpoint", "plot_training_curve"]
