"""``runner=train_rl``: train the RL baseline on ``polo/ObjectNav-v0``: behaviour cloning on
expert demonstrations, then PPO fine-tuning (sb3-contrib's RecurrentPPO, an LSTM policy).

    nice -n 10 python run.py runner=train_rl runner.bc.demos_dir=<runner=demos run dir>/demos

The phases (PIRLNav's recipe, Ramrakhya et al. 2023, at this project's scale):

1. **Behaviour cloning** (``runner.bc``, :mod:`polo.rl.bc`) of the actor on the demonstrations of
   ``runner=demos``, when ``runner.bc.demos_dir`` is set; saved as ``checkpoints/bc.zip``.
2. **Critic warm-up**: the first ``critic_warmup_steps`` PPO timesteps train the critic alone (the
   actor's parameters are frozen), so the first policy updates follow a value function that has
   seen the cloned policy's returns instead of a random one.
3. **PPO** on the habitat-style reward (``polo.rl.env``) for the rest of ``total_timesteps``.

Every ``eval_every`` PPO timesteps (and once after cloning) the policy runs ``eval_episodes``
episodes of ``eval_split`` (sampling its actions, as ``agent=rl`` does); those rows give the
learning curve.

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

import contextlib
import dataclasses
import json
import logging
import math
import os
import time
from collections.abc import Mapping
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from polo.config import env_components, instantiate_node, is_component_config, plain_config
from polo.errors import ConfigError, build_params, check_choice, check_int, check_range
from polo.results import atomic_path
from polo.rl.curves import plot_training_curve, read_train_log
from polo.rl.env import EnvParams
from polo.rl.obs import ObsSpec
from polo.rl.training import (
    CHECKPOINT_RE,
    EnvFactory,
    PPOParams,
    evaluate_policy,
    latest_checkpoint,
)

log = logging.getLogger(__name__)

BC_CHECKPOINT = "bc.zip"
STOP_MASK_LOGIT = 50.0  # ppo_stop="bc": STOP's logit is lowered by this while PPO runs
# keys of runner.bc: the BCParams fields plus the demonstrations directory
BC_KEYS = ("demos_dir", "epochs", "learning_rate", "batch_episodes", "seq_len", "stop_weight",
           "val_fraction", "failed", "failed_weight", "max_grad_norm")


def _make_callback(runner: TrainRLRunner, start_steps: int, t_start: float, wall_offset: float):
    from stable_baselines3.common.callbacks import BaseCallback

    class _Callback(BaseCallback):
        """Checkpoints, the per-rollout training log, the logger node and the progress bar."""

        def __init__(self):
            super().__init__()
            self.bar = None
            self.next_ckpt = (start_steps // runner.checkpoint_every + 1) * runner.checkpoint_every
            self.next_eval = (start_steps // runner.eval_every + 1) * runner.eval_every

        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            runner.freeze_actor(self.model, self.model.num_timesteps < runner.critic_warmup_steps)
            runner.mask_stop(self.model, True)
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
            n = self.model.num_timesteps
            runner.freeze_actor(self.model, n <= runner.critic_warmup_steps)
            row = runner.rollout_metrics(self.model, wall_offset + time.time() - t_start)
            if runner.eval_episodes and n >= self.next_eval:
                row.update(runner.evaluate(self.model))
                self.next_eval = (n // runner.eval_every + 1) * runner.eval_every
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
        total_timesteps: PPO environment steps to train for, over all workers (0 = behaviour
            cloning only).
        n_envs: parallel environments; ``vec_env`` "subproc" runs each in its own process
            (``start_method`` forkserver/spawn/fork), "dummy" runs them in this process.
        obs_width, obs_height: size of the downsampled depth / goal-mask images.
        obs_prev_action: the state ends with a one-hot of the previous action
            (:class:`polo.rl.obs.ObsSpec`); demonstrations recorded without it get it from their
            own actions (:func:`polo.rl.obs.with_prev_action`).
        obs_receptacle: the image gains the detector's receptacle score as a third channel;
            demonstrations recorded without it are re-rendered with ``runner=demos
            runner.replay_from=<their demos dir> runner.obs_receptacle=true``.
        algo: "recurrent_ppo" (sb3-contrib RecurrentPPO, LSTM policy) or "ppo" (memory-less);
            lstm_hidden_size: the LSTMs' width.
        bc: behaviour-cloning node: ``demos_dir`` (a ``runner=demos`` ``demos/`` dir, relative
            to the launch directory; null = no cloning) and the fields of
            :class:`polo.rl.bc.BCParams`.
        critic_warmup_steps: first PPO timesteps that train the critic only (actor frozen).
        ppo_stop: "learn" = PPO's rollouts sample STOP like any action and PPO trains it;
            "bc" = STOP cannot be sampled in PPO's rollouts (its logit is pushed down by
            ``STOP_MASK_LOGIT`` while PPO runs), so PPO fine-tunes how the policy moves under
            the geodesic-progress reward while the STOP head keeps its cloned weights, which the
            saved policy and the evaluations use. Why: with ``learn``, wrong STOPs outnumber
            right ones in the rollouts and PPO learns never to stop (docs/results/rl/).
        stop_threshold: the policy's STOP rule, stored in the policy file and used by its
            evaluations and by ``agent=rl`` (:func:`polo.rl.policy.choose_action`): STOP when
            its probability reaches this value; None = STOP sampled like any action. PPO's
            rollouts always sample.
        eval_split, eval_episodes, eval_every: the learning curve's evaluation, every
            ``eval_every`` PPO timesteps and after cloning, on the first ``eval_episodes``
            episodes of ``eval_split`` (0 = none).
        init_stop_bias: added to the initial STOP logit of a policy trained from scratch (not
            after cloning); with a uniform initial policy a quarter of all actions would end the
            episode, and the agent would hardly ever move far enough to learn from the geodesic
            reward.
        resume: continue from the newest checkpoint in ``output_dir`` (False refuses a directory
            that already holds checkpoints, so no run overwrites another).
        checkpoint_every: timesteps between checkpoints; ``keep_checkpoints`` newest are kept.
        max_wall_s: stop PPO early (and save) once this command has run this long, cloning and
            evaluations included; None = no limit.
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
        obs_prev_action: bool,
        obs_receptacle: bool,
        algo: str,
        lstm_hidden_size: int,
        bc: Mapping | None,
        critic_warmup_steps: int,
        ppo_stop: str,
        stop_threshold: float | None,
        eval_split: str,
        eval_episodes: int,
        eval_every: int,
        init_stop_bias: float,
        resume: bool,
        resume_from: str | None,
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
        check_int("runner.total_timesteps", total_timesteps, 0)
        check_int("runner.n_envs", n_envs, 1)
        check_choice("runner.vec_env", vec_env, ("subproc", "dummy"))
        check_choice("runner.start_method", start_method, ("forkserver", "spawn", "fork"))
        if self.ppo.batch_size > self.ppo.n_steps * n_envs:
            raise ConfigError("runner.batch_size", f"{self.ppo.batch_size} exceeds n_steps * "
                              f"n_envs = {self.ppo.n_steps * n_envs}")
        check_range("runner.init_stop_bias", init_stop_bias, -20, 20)
        from polo.rl.bc import BCParams
        from polo.rl.policy import ALGORITHMS

        check_choice("runner.algo", algo, ALGORITHMS)
        check_int("runner.lstm_hidden_size", lstm_hidden_size, 1)
        bc = dict(plain_config(bc) or {})
        unknown = sorted(set(bc) - set(BC_KEYS))
        if unknown:
            raise ConfigError(f"runner.bc.{unknown[0]}", f"unknown key; runner.bc takes {BC_KEYS}")
        self.demos_dir = bc.pop("demos_dir", None)
        self.bc = build_params(BCParams, bc, "runner.bc") if self.demos_dir else None
        if self.demos_dir and algo != "recurrent_ppo":
            raise ConfigError("runner.bc.demos_dir", "behaviour cloning needs runner.algo="
                              "recurrent_ppo")
        check_int("runner.critic_warmup_steps", critic_warmup_steps, 0)
        if stop_threshold is not None:
            check_range("runner.stop_threshold", stop_threshold, 0, 1, lo_open=True)
        self.stop_threshold = None if stop_threshold is None else float(stop_threshold)
        check_choice("runner.eval_split", eval_split, ("train", "val", "test"))
        check_int("runner.eval_episodes", eval_episodes, 0)
        check_int("runner.eval_every", eval_every, 1)
        check_int("runner.checkpoint_every", checkpoint_every, 1)
        check_int("runner.keep_checkpoints", keep_checkpoints, 1)
        if max_wall_s is not None:
            check_range("runner.max_wall_s", max_wall_s, 0, lo_open=True)
        check_int("runner.torch_threads", torch_threads, 1)

        self.sim, self.detector = plain_config(sim), plain_config(detector)
        for key, node in (("runner.sim", self.sim), ("runner.detector", self.detector)):
            if node is None:
                raise ConfigError(key, "is required")
            if not is_component_config(node) and n_envs > 1:
                raise ConfigError(
                    key,
                    "n_envs > 1 needs the component's config (each worker "
                    "builds its own), not an instantiated object",
                )
        self.output_dir = Path(output_dir)
        self.total_timesteps, self.n_envs = int(total_timesteps), int(n_envs)
        self.vec_env, self.start_method = vec_env, start_method
        self.obs_spec = ObsSpec(width=int(obs_width), height=int(obs_height),
                                max_depth=self._max_depth(), max_steps=self.env_params.max_steps,
                                prev_action=bool(obs_prev_action),
                                receptacle=bool(obs_receptacle))
        self.algo, self.lstm_hidden_size = algo, int(lstm_hidden_size)
        self.critic_warmup_steps = int(critic_warmup_steps)
        check_choice("runner.ppo_stop", ppo_stop, ("learn", "bc"))
        self.ppo_stop = str(ppo_stop)
        self.eval_split, self.eval_episodes = eval_split, int(eval_episodes)
        self.eval_every = int(eval_every)
        self._eval_env = None
        self.bc_demo_env_steps = 0
        self.init_stop_bias = float(init_stop_bias)
        self.resume = bool(resume)
        self.resume_from = None if resume_from in (None, "") else Path(resume_from)
        if self.resume_from is not None and not self.resume_from.is_file():
            from polo.errors import CheckpointError

            raise CheckpointError(f"runner.resume_from: {self.resume_from} not found (a policy or "
                                  "checkpoint zip of runner=train_rl, e.g. "
                                  "polo/assets/rl/policy.zip)")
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
        self.save_model(model, path)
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

    def rollout_metrics(self, model, wall_s: float) -> dict:
        """Episode statistics over the last 100 episodes, plus PPO's latest update losses."""
        eps = list(model.ep_info_buffer)

        def mean(key):
            vals = [float(e[key]) for e in eps if key in e]
            return float(np.mean(vals)) if vals else None

        row = {
            "phase": "ppo",
            "timesteps": int(model.num_timesteps),
            "env_steps": self.bc_demo_env_steps + int(model.num_timesteps),
            "critic_warmup_steps": self.critic_warmup_steps,
            "actor_frozen": bool(getattr(model, "_polo_actor_frozen", False)),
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

    def _seed_from(self, path: Path) -> tuple[int, Path]:
        """Start an empty run dir from a committed policy (``runner.resume_from``): the policy
        becomes ``checkpoints/ppo_<its timesteps>.zip`` and the ``train_log.jsonl`` beside it (if
        any) the run's log, so the run continues that training where it stopped."""
        import shutil
        import zipfile

        from polo.rl.policy import zip_data

        try:
            steps = int(zip_data(path)["num_timesteps"])
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
            from polo.errors import CheckpointError

            raise CheckpointError(f"runner.resume_from: {path} is not a policy zip of "
                                  f"runner=train_rl ({type(exc).__name__})") from None
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        dest = self.checkpoint_dir / f"ppo_{steps}.zip"
        shutil.copyfile(path, dest)
        log_src = path.parent / "train_log.jsonl"
        if log_src.is_file() and not self.log_path.exists():
            shutil.copyfile(log_src, self.log_path)
        log.info("train_rl: run dir seeded from %s (%d timesteps)", path, steps)
        return steps, dest

    # -- phases ------------------------------------------------------------------------------
    @staticmethod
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

    def mask_stop(self, model, masked: bool) -> None:
        """With ``ppo_stop="bc"``: push the STOP logit down by ``STOP_MASK_LOGIT`` (rollouts
        and PPO updates: STOP is never sampled and gets no gradient) or restore it (evaluations,
        saved files). No-op otherwise."""
        if self.ppo_stop != "bc" or getattr(model, "_polo_stop_masked", False) == masked:
            return
        import torch

        from polo.types import Action

        with torch.no_grad():
            bias = model.policy.action_net.bias
            bias[int(Action.STOP)] += -STOP_MASK_LOGIT if masked else STOP_MASK_LOGIT
        model._polo_stop_masked = masked

    @contextlib.contextmanager
    def stop_unmasked(self, model):
        """The STOP logit unmasked for the block (saving, evaluating), then as it was."""
        masked = bool(getattr(model, "_polo_stop_masked", False))
        self.mask_stop(model, False)
        try:
            yield
        finally:
            self.mask_stop(model, masked)

    def save_model(self, model, path: Path) -> None:
        """``model.save`` to ``path`` atomically, with the STOP logit unmasked."""
        with self.stop_unmasked(model), atomic_path(path, ".zip") as tmp:
            model.save(tmp)

    def evaluate(self, model) -> dict:
        """The learning curve's evaluation: ``eval_episodes`` of ``eval_split``, in-process."""
        from polo.rl.env import ObjectNavEnv

        if self._eval_env is None:
            params = {**asdict(self.env_params), "split": self.eval_split,
                      "episodes": self.eval_episodes}
            self._eval_env = ObjectNavEnv(seed=self.seed, obs_spec=self.obs_spec.to_dict(),
                                          **params, **env_components(self.sim, self.detector))
        t = time.time()
        with self.stop_unmasked(model):
            out = evaluate_policy(model, self._eval_env, self._eval_env.pool, seed=self.seed,
                                  stop_threshold=self.stop_threshold)
        out.update({"eval/split": self.eval_split, "eval/wall_s": round(time.time() - t, 1)})
        log.info("train_rl: eval at %d timesteps: success %.2f, reward %.2f (%.0f s)",
                 model.num_timesteps, out["eval/success"], out["eval/reward"],
                 out["eval/wall_s"])
        return out

    def behaviour_clone(self, model) -> dict:
        """Phase 1: clone the demonstrations into ``model``'s actor; log one row per epoch."""
        from polo.rl.bc import behaviour_clone
        from polo.rl.demos import load_demos
        from polo.rl.obs import with_prev_action

        demos = load_demos(self.demos_dir, only_success=False)
        for d in demos:
            spec = ObsSpec.from_dict(d["obs_spec"])
            if self.obs_spec.prev_action and not spec.prev_action:
                d["state"] = with_prev_action(d["state"], d["action"])
                spec = dataclasses.replace(spec, prev_action=True)
            if spec != self.obs_spec:
                raise ConfigError("runner.bc.demos_dir", f"{self.demos_dir}: demonstration "
                                  f"{d['expert']}/{d['episode_id']} was recorded with "
                                  f"{spec}, the policy observes {self.obs_spec}"
                                  + ("; re-render them with runner=demos runner.replay_from="
                                     f"{self.demos_dir} runner.obs_receptacle=true"
                                     if self.obs_spec.receptacle and not spec.receptacle
                                     else ""))
        t = time.time()
        kept = [r for r in read_train_log(self.log_path)
                if r.get("phase") not in ("bc", "bc_epoch")]
        self.log_path.write_text("".join(json.dumps(r) + "\n" for r in kept))
        log.info("train_rl: behaviour cloning on %d demonstrations from %s", len(demos),
                 self.demos_dir)
        summary = behaviour_clone(
            model.policy, demos, self.bc, seed=self.seed, progress=self.progress,
            on_epoch=lambda row: self.append_log({"phase": "bc_epoch", "timesteps": 0,
                                                  "env_steps": 0, **row}))
        summary["bc_wall_s"] = round(time.time() - t, 1)
        return summary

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
        if is_component_config(self.sim):  # the sim config owns the depth range (sim.camera)
            cam = self.sim.get("camera")
            if not isinstance(cam, Mapping) or "max_depth" not in cam:
                raise ConfigError("runner.sim.camera.max_depth", "is required (the depth range)")
            return float(cam["max_depth"])
        return float(self.sim.camera.max_depth)

    def _build_model(self, vec, found, obs_spec):
        """The model to train on: resumed from the newest PPO checkpoint, else the cloned policy
        (``checkpoints/bc.zip``, made here on the first run with demonstrations), else new."""
        import torch

        from polo.rl.policy import (
            SPEC_ATTRIBUTE,
            STOP_ATTRIBUTE,
            algorithm_class,
            load_policy,
            policy_kwargs,
        )
        from polo.types import Action

        bc_path = self.checkpoint_dir / BC_CHECKPOINT
        if found is None and self.bc is not None and bc_path.is_file():
            found = (0, bc_path)
        if found is not None:
            ckpt = found[1]
            log.info("train_rl: resuming from %s", ckpt)
            model, spec = load_policy(ckpt, device=self.device, env=vec)
            if spec != obs_spec:
                raise ConfigError("runner.resume", f"{ckpt} was trained with another "
                                  "observation spec; choose another hydra.run.dir")
            self.bc_demo_env_steps = int(getattr(model, "polo_bc", {}).get("bc_demo_env_steps",
                                                                            0))
            setattr(model, STOP_ATTRIBUTE, self.stop_threshold)
            return model
        kwargs = dict(policy="MultiInputLstmPolicy" if self.algo == "recurrent_ppo"
                      else "MultiInputPolicy", env=vec, seed=self.seed, device=self.device,
                      verbose=0, policy_kwargs=policy_kwargs(self.algo, self.lstm_hidden_size),
                      **asdict(self.ppo))
        model = algorithm_class(self.algo)(**kwargs)
        setattr(model, SPEC_ATTRIBUTE, obs_spec.to_dict())
        setattr(model, STOP_ATTRIBUTE, self.stop_threshold)
        if self.bc is None:
            with torch.no_grad():
                model.policy.action_net.bias[int(Action.STOP)] += self.init_stop_bias
            return model
        summary = self.behaviour_clone(model)
        self.bc_demo_env_steps = summary["bc_demo_env_steps"]
        model.polo_bc = summary
        row = {"phase": "bc", "timesteps": 0, "env_steps": self.bc_demo_env_steps, **summary}
        if self.eval_episodes:
            row.update(self.evaluate(model))
        self.append_log(row)
        self.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(bc_path, ".zip") as tmp:
            model.save(tmp)
        return model

    def run(self) -> dict:
        import torch
        from stable_baselines3.common.logger import configure

        torch.set_num_threads(self.torch_threads)
        self.output_dir.mkdir(parents=True, exist_ok=True)
        found = latest_checkpoint(self.checkpoint_dir)
        if found is None and self.resume_from is not None:
            found = self._seed_from(self.resume_from)
        if (found is not None or (self.checkpoint_dir / BC_CHECKPOINT).is_file()) \
                and not self.resume:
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
            model = self._build_model(vec, found, obs_spec)
            model.set_logger(configure(None, []))
            start = int(model.num_timesteps)
            # rows logged after the checkpoint we resume from belong to lost progress
            rows = [r for r in read_train_log(self.log_path)
                    if r.get("phase", "ppo") != "ppo" or r["timesteps"] <= start]
            self.log_path.write_text("".join(json.dumps(r) + "\n" for r in rows))
            ppo_rows = [r for r in rows if r.get("phase", "ppo") == "ppo"]
            wall_offset = float(ppo_rows[-1]["wall_s"]) if ppo_rows else 0.0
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
            evals = [r for r in read_train_log(self.log_path) if r.get("eval/success") is not None]
            if self.eval_episodes and (not evals or evals[-1]["timesteps"] < model.num_timesteps):
                self.append_log({"phase": "eval", "timesteps": int(model.num_timesteps),
                                 "env_steps": self.bc_demo_env_steps + int(model.num_timesteps),
                                 **self.evaluate(model)})
            self.mask_stop(model, False)
            self.save_model(model, self.policy_path)
            plot_training_curve(self.log_path, self.output_dir / "training_curve.png")
            rows = read_train_log(self.log_path)
            last = next((r for r in reversed(rows) if r.get("train/ep_rew_mean") is not None), {})
            last_eval = next((r for r in reversed(rows) if r.get("eval/success") is not None), {})
            ppo_rows = [r for r in rows if r.get("phase", "ppo") == "ppo"]
            summary = {
                "algo": self.algo,
                "timesteps": int(model.num_timesteps),
                "wall_time_s": round(time.time() - t0, 1),
                "train_wall_time_s": ppo_rows[-1]["wall_s"] if ppo_rows else 0.0,
                **dict(getattr(model, "polo_bc", {}) or {}),
                "critic_warmup_steps": self.critic_warmup_steps,
                **{k: v for k, v in last_eval.items() if k.startswith("eval/")},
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
