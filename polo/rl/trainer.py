"""One training run of the RL baseline (``runner=train_rl``): behaviour cloning, the critic
warm-up and PPO, with checkpoints, resumption, the training log, the learning curve's evaluations
and the run's summary. Takes plain values and factories (:class:`polo.rl.training.TrainParams`,
an :class:`ObsSpec`, a factory of the environment's components); the runner makes them from the
config."""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from polo.errors import ConfigError, check_choice
from polo.rl.checkpoints import RunFiles
from polo.rl.curves import plot_training_curve
from polo.rl.heads import mask_stop, save_model, stop_unmasked
from polo.rl.obs import ObsSpec
from polo.rl.training import EnvFactory, TrainParams, evaluate_policy, latest_checkpoint

log = logging.getLogger(__name__)


def check_demos(demos: list[dict], obs_spec: ObsSpec, demos_dir) -> None:
    """Refuse demonstrations recorded with another observation than ``obs_spec``; those recorded
    without the previous action in the state get it from their own actions (in place)."""
    from polo.rl.obs import with_prev_action

    for d in demos:
        spec = ObsSpec.from_dict(d["obs_spec"])
        if obs_spec.prev_action and not spec.prev_action:
            d["state"] = with_prev_action(d["state"], d["action"])
            spec = dataclasses.replace(spec, prev_action=True)
        if spec != obs_spec:
            raise ConfigError("runner.bc.demos_dir", f"{demos_dir}: demonstration "
                              f"{d['expert']}/{d['episode_id']} was recorded with "
                              f"{spec}, the policy observes {obs_spec}"
                              + ("; re-render them with runner=demos runner.replay_from="
                                 f"{demos_dir} runner.obs_receptacle=true"
                                 if obs_spec.receptacle and not spec.receptacle
                                 else ""))


class RLTrainer:
    """Behaviour cloning, then PPO, into one run directory (re-running resumes).

    Args:
        output_dir: the run directory.
        params: the run's settings.
        obs_spec: what the policy observes.
        ppo_stop: "learn" | "bc" (STOP masked in PPO's rollouts; :mod:`polo.rl.heads`).
        resume_from: a policy zip an empty run directory starts from (None = none).
        make_components: ``make_components()`` -> :class:`polo.rl.env.ObjectNavEnv`'s component
            keywords (``make_sim``/``make_detector`` factories or ``sim``/``detector`` objects),
            called once for the training environments and once for the evaluation's.
        make_logger: ``make_logger()`` -> the experiment logger (or None), made when the run
            starts; receives ``train/*`` metrics per rollout.
        config: the resolved run config, stored in ``train_config.json``.
    """

    def __init__(self, *, output_dir: str | Path, params: TrainParams, obs_spec: ObsSpec,
                 ppo_stop: str, resume_from: str | Path | None,
                 make_components: Callable[[], dict],
                 make_logger: Callable[[], Any] | None = None, config: dict | None = None):
        check_choice("runner.ppo_stop", ppo_stop, ("learn", "bc"))
        self.ppo_stop = str(ppo_stop)
        self.resume_from = None if resume_from in (None, "") else Path(resume_from)
        if self.resume_from is not None and not self.resume_from.is_file():
            from polo.errors import CheckpointError

            raise CheckpointError(f"runner.resume_from: {self.resume_from} not found (a policy or "
                                  "checkpoint zip of runner=train_rl, e.g. "
                                  "polo/assets/rl/policy.zip)")
        self.p = params
        self.obs_spec = obs_spec
        self.files = RunFiles(output_dir, params.keep_checkpoints)
        self.output_dir = self.files.output_dir
        self.make_components = make_components
        self.make_logger = make_logger
        self.config = config or {}
        self.logger = None
        self._eval_env = None
        self.bc_demo_env_steps = 0

    def append_log(self, row: dict) -> None:
        self.files.append_log(row, self.logger)

    def save_checkpoint(self, model) -> Path:
        return self.files.save_checkpoint(model)

    def evaluate(self, model) -> dict:
        """The learning curve's evaluation: ``eval_episodes`` of ``eval_split``, in-process."""
        from polo.rl.env import ObjectNavEnv

        p = self.p
        if self._eval_env is None:
            params = {**asdict(p.env), "split": p.eval_split, "episodes": p.eval_episodes}
            self._eval_env = ObjectNavEnv(seed=p.seed, obs_spec=self.obs_spec.to_dict(),
                                          **params, **self.make_components())
        t = time.time()
        with stop_unmasked(model):
            out = evaluate_policy(model, self._eval_env, self._eval_env.pool, seed=p.seed,
                                  stop_threshold=p.stop_threshold)
        out.update({"eval/split": p.eval_split, "eval/wall_s": round(time.time() - t, 1)})
        log.info("train_rl: eval at %d timesteps: success %.2f, reward %.2f (%.0f s)",
                 model.num_timesteps, out["eval/success"], out["eval/reward"],
                 out["eval/wall_s"])
        return out

    def behaviour_clone(self, model) -> dict:
        """Phase 1: clone the demonstrations into ``model``'s actor; log one row per epoch."""
        from polo.rl.bc import behaviour_clone
        from polo.rl.demos import load_demos

        demos_dir = self.p.demos_dir
        demos = load_demos(demos_dir, only_success=False)
        check_demos(demos, self.obs_spec, demos_dir)
        t = time.time()
        self.files.keep_log_rows(lambda r: r.get("phase") not in ("bc", "bc_epoch"))
        log.info("train_rl: behaviour cloning on %d demonstrations from %s", len(demos),
                 demos_dir)
        summary = behaviour_clone(
            model.policy, demos, self.p.bc, seed=self.p.seed, progress=self.p.progress,
            on_epoch=lambda row: self.append_log({"phase": "bc_epoch", "timesteps": 0,
                                                  "env_steps": 0, **row}))
        summary["bc_wall_s"] = round(time.time() - t, 1)
        return summary

    def make_vec_env(self):
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

        p = self.p
        kwargs = {**asdict(p.env), "seed": p.seed, "obs_spec": self.obs_spec.to_dict(),
                  **self.make_components()}
        fns = [EnvFactory(kwargs, p.torch_threads) for _ in range(p.n_envs)]
        if p.vec_env == "subproc" and p.n_envs > 1:
            return SubprocVecEnv(fns, start_method=p.start_method)
        return DummyVecEnv(fns)

    def build_model(self, vec, found):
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

        p, obs_spec, bc_path = self.p, self.obs_spec, self.files.bc_path
        if found is None and p.bc is not None and bc_path.is_file():
            found = (0, bc_path)
        if found is not None:
            ckpt = found[1]
            log.info("train_rl: resuming from %s", ckpt)
            model, spec = load_policy(ckpt, device=p.device, env=vec)
            if spec != obs_spec:
                raise ConfigError("runner.resume", f"{ckpt} was trained with another "
                                  "observation spec; choose another hydra.run.dir")
            self.bc_demo_env_steps = int(getattr(model, "polo_bc", {}).get("bc_demo_env_steps",
                                                                            0))
            setattr(model, STOP_ATTRIBUTE, p.stop_threshold)
            return model
        kwargs = dict(policy="MultiInputLstmPolicy" if p.algo == "recurrent_ppo"
                      else "MultiInputPolicy", env=vec, seed=p.seed, device=p.device,
                      verbose=0, policy_kwargs=policy_kwargs(p.algo, p.lstm_hidden_size),
                      **asdict(p.ppo))
        model = algorithm_class(p.algo)(**kwargs)
        setattr(model, SPEC_ATTRIBUTE, obs_spec.to_dict())
        setattr(model, STOP_ATTRIBUTE, p.stop_threshold)
        if p.bc is None:
            with torch.no_grad():
                model.policy.action_net.bias[int(Action.STOP)] += p.init_stop_bias
            return model
        summary = self.behaviour_clone(model)
        self.bc_demo_env_steps = summary["bc_demo_env_steps"]
        model.polo_bc = summary
        row = {"phase": "bc", "timesteps": 0, "env_steps": self.bc_demo_env_steps, **summary}
        if p.eval_episodes:
            row.update(self.evaluate(model))
        self.append_log(row)
        self.files.checkpoint_dir.mkdir(parents=True, exist_ok=True)
        save_model(model, bc_path)
        return model

    def learn(self, model, t0: float) -> None:
        """PPO from the model's timesteps up to ``total_timesteps`` (none left: nothing); the
        log's rows after the checkpoint resumed from are dropped first."""
        from polo.rl.callback import TrainCallback

        p = self.p
        start = int(model.num_timesteps)
        # rows logged after the checkpoint we resume from belong to lost progress
        rows = self.files.keep_log_rows(lambda r: r.get("phase", "ppo") != "ppo"
                                        or r["timesteps"] <= start)
        ppo_rows = [r for r in rows if r.get("phase", "ppo") == "ppo"]
        wall_offset = float(ppo_rows[-1]["wall_s"]) if ppo_rows else 0.0
        remaining = p.total_timesteps - start
        if remaining <= 0:
            return
        callback = TrainCallback(
            total_timesteps=p.total_timesteps, start_steps=start,
            checkpoint_every=p.checkpoint_every, eval_every=p.eval_every,
            critic_warmup_steps=p.critic_warmup_steps, mask_stop=self.ppo_stop == "bc",
            max_wall_s=p.max_wall_s, t_start=t0, wall_offset=wall_offset,
            env_steps_offset=self.bc_demo_env_steps, progress=p.progress,
            save_checkpoint=self.save_checkpoint,
            evaluate=self.evaluate if p.eval_episodes else None, record=self.append_log)
        try:
            model.learn(total_timesteps=remaining, callback=callback,
                        reset_num_timesteps=False, log_interval=1)
        except KeyboardInterrupt:
            self.save_checkpoint(model)  # resume picks up from here
            raise
        self.save_checkpoint(model)

    def summary(self, model, t0: float) -> dict:
        """``train_summary.json``'s content: the run's last rollout and evaluation."""
        rows = self.files.read_log()
        last = next((r for r in reversed(rows) if r.get("train/ep_rew_mean") is not None), {})
        last_eval = next((r for r in reversed(rows) if r.get("eval/success") is not None), {})
        ppo_rows = [r for r in rows if r.get("phase", "ppo") == "ppo"]
        return {
            "algo": self.p.algo,
            "timesteps": int(model.num_timesteps),
            "wall_time_s": round(time.time() - t0, 1),
            "train_wall_time_s": ppo_rows[-1]["wall_s"] if ppo_rows else 0.0,
            **dict(getattr(model, "polo_bc", {}) or {}),
            "critic_warmup_steps": self.p.critic_warmup_steps,
            **{k: v for k, v in last_eval.items() if k.startswith("eval/")},
            "n_envs": self.p.n_envs,
            "ep_rew_mean": last.get("train/ep_rew_mean"),
            "ep_len_mean": last.get("train/ep_len_mean"),
            "success": last.get("train/success"),
            "policy_path": str(self.files.policy_path),
            "cores": os.cpu_count(),
        }

    def start(self):
        """Refuse a run directory with checkpoints unless resuming, seed an empty one from
        ``resume_from``, write ``train_config.json`` and start the logger; the checkpoint to
        resume from (or None)."""
        files = self.files
        self.output_dir.mkdir(parents=True, exist_ok=True)
        found = latest_checkpoint(files.checkpoint_dir)
        if found is None and self.resume_from is not None:
            found = files.seed_from(self.resume_from)
        if (found is not None or files.bc_path.is_file()) and not self.p.resume:
            raise ConfigError(
                "runner.resume",
                f"{self.output_dir} already holds checkpoints; "
                "set runner.resume=true or choose another hydra.run.dir",
            )
        (self.output_dir / "train_config.json").write_text(
            json.dumps(self.config, indent=1, sort_keys=True, default=str)
        )
        self.logger = self.make_logger() if self.make_logger is not None else None
        if self.logger is not None:
            self.logger.start(
                name=self.output_dir.name,
                config=self.config,
                output_dir=str(self.output_dir),
                group="train_rl",
            )
        return found

    def run(self) -> dict:
        """The whole run; the summary (also in ``train_summary.json``)."""
        import torch
        from stable_baselines3.common.logger import configure

        torch.set_num_threads(self.p.torch_threads)
        found = self.start()
        vec = self.make_vec_env()
        exit_code = 0
        t0 = time.time()
        try:
            model = self.build_model(vec, found)
            model.set_logger(configure(None, []))
            self.learn(model, t0)
            evals = [r for r in self.files.read_log() if r.get("eval/success") is not None]
            if self.p.eval_episodes and (not evals
                                         or evals[-1]["timesteps"] < model.num_timesteps):
                self.append_log({"phase": "eval", "timesteps": int(model.num_timesteps),
                                 "env_steps": self.bc_demo_env_steps + int(model.num_timesteps),
                                 **self.evaluate(model)})
            mask_stop(model, False)
            save_model(model, self.files.policy_path)
            plot_training_curve(self.files.log_path, self.output_dir / "training_curve.png")
            summary = self.summary(model, t0)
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
