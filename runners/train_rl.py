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

import functools
from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from polo.config import env_components, instantiate_node, is_component_config, plain_config
from polo.errors import ConfigError, build_params
from polo.rl.env import EnvParams
from polo.rl.obs import ObsSpec
from polo.rl.trainer import RLTrainer
from polo.rl.training import PPOParams, TrainParams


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
            :data:`polo.rl.heads.STOP_MASK_LOGIT` while PPO runs), so PPO fine-tunes how the
            policy moves under the geodesic-progress reward while the STOP head keeps its cloned
            weights, which the saved policy and the evaluations use. Why: with ``learn``, wrong
            STOPs outnumber right ones in the rollouts and PPO learns never to stop
            (docs/results/rl/).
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
            :class:`polo.rl.training.PPOParams`), each checked once by its dataclass.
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
        env_params = build_params(EnvParams, env, "runner")
        ppo = build_params(PPOParams, params, "runner")
        self.params = TrainParams(
            env=env_params, ppo=ppo, total_timesteps=total_timesteps, n_envs=n_envs,
            vec_env=vec_env, start_method=start_method, init_stop_bias=init_stop_bias,
            algo=algo, lstm_hidden_size=lstm_hidden_size, bc=plain_config(bc),
            critic_warmup_steps=critic_warmup_steps, stop_threshold=stop_threshold,
            eval_split=eval_split, eval_episodes=eval_episodes, eval_every=eval_every,
            checkpoint_every=checkpoint_every, keep_checkpoints=keep_checkpoints,
            max_wall_s=max_wall_s, torch_threads=torch_threads, resume=resume,
            progress=progress, seed=seed, device=device)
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
        self.obs_spec = ObsSpec(width=int(obs_width), height=int(obs_height),
                                max_depth=self._max_depth(), max_steps=env_params.max_steps,
                                prev_action=bool(obs_prev_action),
                                receptacle=bool(obs_receptacle))
        self.trainer = RLTrainer(
            output_dir=output_dir, params=self.params, obs_spec=self.obs_spec,
            ppo_stop=ppo_stop, resume_from=resume_from,
            make_components=functools.partial(env_components, self.sim, self.detector),
            make_logger=functools.partial(instantiate_node, logger), config=config)

    def _max_depth(self) -> float:
        if is_component_config(self.sim):  # the sim config owns the depth range (sim.camera)
            cam = self.sim.get("camera")
            if not isinstance(cam, Mapping) or "max_depth" not in cam:
                raise ConfigError("runner.sim.camera.max_depth", "is required (the depth range)")
            return float(cam["max_depth"])
        return float(self.sim.camera.max_depth)

    def run(self) -> dict:
        return self.trainer.run()


__all__ = ["TrainRLRunner"]
