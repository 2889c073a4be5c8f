"""``polo/ObjectNav-v0``: a Gymnasium environment over the simulator and the detector.

Observation: :func:`polo.rl.obs.build_observation` (downsampled depth + goal mask, GPS + compass
relative to the start, step fraction, goal one-hot). Actions: the four :class:`polo.types.Action`
values. Reward (habitat's ObjectNav reward): the decrease of the geodesic distance to the nearest
success region, ``success_reward`` on a successful STOP, minus ``slack_reward`` every step; by
default a failed STOP is also charged the slack of the steps it skips (see ``ObjectNavEnv``).
STOP terminates; ``max_steps`` truncates.

The environment uses exactly the evaluation components: pass instantiated ``sim`` / ``detector``
objects, or zero-argument factories ``make_sim`` / ``make_detector`` that the environment calls
once. A factory such as ``functools.partial(MujocoHouseSim, **kwargs)`` pickles, so every worker
process of a vectorised environment builds its own simulator; the training runner
(``runners/train_rl.py``) makes them from the config nodes ``sim`` and ``detector``::

    from functools import partial

    import gymnasium as gym

    import polo  # registers polo/ObjectNav-v0 (gym.make("polo/ObjectNav-v0") alone: polo.envs)
    from polo.perception.detector import DeticLikeDetector
    from polo.sim.mujoco_sim import MujocoHouseSim

    env = gym.make("polo/ObjectNav-v0", make_sim=partial(MujocoHouseSim, **sim_kwargs),
                   make_detector=partial(DeticLikeDetector, **detector_kwargs), **env_params)

with ``env_params`` every field of :class:`EnvParams` (``polo.testing.env_params()`` gives those
of ``runner=train_rl``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from polo.episode import episode_seed
from polo.errors import ConfigError, build_params, check_choice, check_int, check_range
from polo.metrics.episode import is_success
from polo.planning.follower import sample_field
from polo.rl.obs import ObsSpec, build_observation, observation_space
from polo.types import Action, Detection, Detector, EpisodeSpec, Observation, Pose, Simulator


@dataclass(frozen=True)
class EnvParams:
    """The episode pool and the reward of :class:`ObjectNavEnv` (``runner=train_rl`` sets every
    field; errors name them as its keys, ``runner.<field>``).

    Args:
        split: episode split to draw from (train; val/test are for evaluation).
        episodes: size of the episode pool (the first ``episodes`` of the split; None = all).
        max_steps: truncation horizon (``runner=train_rl`` sets evaluation's, ``sim.max_steps``).
        success_reward: bonus for STOP inside the success region.
        slack_reward: penalty per step.
        charge_remaining_slack: a failed STOP also pays the slack of the steps it skips
            (``slack_reward * (max_steps - steps)``), so ending an episode is never a way to
            dodge the per-step penalty. Without it short PPO runs collapse to STOP at step 1,
            the best a policy that cannot yet find the goal can do under habitat's reward.
    """

    split: str
    episodes: int | None
    max_steps: int
    success_reward: float
    slack_reward: float
    charge_remaining_slack: bool

    def __post_init__(self) -> None:
        k = "runner."
        check_choice(k + "split", self.split, ("train", "val", "test"))
        if self.episodes is not None:
            object.__setattr__(self, "episodes", check_int(k + "episodes", self.episodes, 1))
        object.__setattr__(self, "max_steps", check_int(k + "max_steps", self.max_steps, 1))
        for name in ("success_reward", "slack_reward"):
            check_range(k + name, getattr(self, name), 0)
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "charge_remaining_slack", bool(self.charge_remaining_slack))


class ObjectNavEnv(gym.Env):
    """ObjectNav over :class:`polo.types.Simulator` + :class:`polo.types.Detector`.

    Args:
        sim, detector: instantiated components; or
        make_sim, make_detector: zero-argument factories of them, called once here.
        obs_spec: observation settings (:class:`ObsSpec` or its fields as a mapping).
        seed: salt of the per-episode detector seeds.
        params: every field of :class:`EnvParams` (episode pool and reward).

    ``reset(options={"episode": spec})`` runs a given :class:`EpisodeSpec`; otherwise episodes
    are drawn from the pool in a random order that is reshuffled after every pass (seeded by
    ``reset(seed=...)``).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        *,
        sim: Simulator | None = None,
        detector: Detector | None = None,
        make_sim: Callable[[], Simulator] | None = None,
        make_detector: Callable[[], Detector] | None = None,
        obs_spec: ObsSpec | Mapping | None = None,
        seed: int = 0,
        **params: Any,
    ):
        p = self.params = build_params(EnvParams, params, "runner")
        for name, instance, factory in (("sim", sim, make_sim),
                                        ("detector", detector, make_detector)):
            if (instance is None) == (factory is None):
                raise ConfigError("rl.env", f"needs either {name} (an instance) or make_{name} "
                                  "(a zero-argument factory)")
        self.sim = sim if sim is not None else make_sim()
        self.detector = detector if detector is not None else make_detector()
        if obs_spec is None:
            obs_spec = ObsSpec(max_depth=float(self.sim.camera.max_depth), max_steps=p.max_steps)
        elif isinstance(obs_spec, Mapping):
            obs_spec = ObsSpec.from_dict(dict(obs_spec))
        self.spec_obs: ObsSpec = obs_spec
        self.split, self.n_episodes, self.max_steps = p.split, p.episodes, p.max_steps
        self.success_reward, self.slack_reward = p.success_reward, p.slack_reward
        self.charge_remaining_slack = p.charge_remaining_slack
        self.seed_salt = int(seed)

        self.observation_space = observation_space(self.spec_obs)
        self.action_space = spaces.Discrete(len(Action))

        self._pool: list[EpisodeSpec] | None = None
        self._order: np.ndarray = np.zeros(0, dtype=np.int64)
        self._cursor = 0
        self.episode: EpisodeSpec | None = None
        self._start: Pose | None = None
        self._obs: Observation | None = None
        self.last_detection: Detection | None = None
        self._steps = 0
        self._prev_action: int | None = None
        self._distance = math.inf

    # -- episodes ----------------------------------------------------------------------------
    @property
    def pool(self) -> list[EpisodeSpec]:
        if self._pool is None:
            self._pool = list(self.sim.episodes(self.split, self.n_episodes))
            if not self._pool:
                raise ConfigError("runner.split", f"the simulator has no {self.split!r} episodes")
        return self._pool

    def _next_episode(self) -> EpisodeSpec:
        if self._cursor >= len(self._order):
            self._order = self.np_random.permutation(len(self.pool))
            self._cursor = 0
        ep = self.pool[int(self._order[self._cursor])]
        self._cursor += 1
        return ep

    @property
    def last_observation(self) -> Observation | None:
        """The simulator's latest raw observation (with :attr:`last_detection`, the percept an
        agent would get at this step)."""
        return self._obs

    def _geodesic(self, pose: Pose) -> float:
        truth = self.sim.truth
        d = float(
            sample_field(truth.geodesic, truth.grid, np.array([pose.x]), np.array([pose.y]))[0]
        )
        return d

    def _observe(self, obs: Observation) -> dict[str, np.ndarray]:
        detection = self.detector(obs)
        self.last_detection = detection
        return build_observation(
            self.spec_obs,
            obs,
            detection,
            start=self._start,
            step=self._steps,
            goal_category=self.episode.goal_category,
            prev_action=self._prev_action,
        )

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:  # a seeded reset restarts the episode order
            self._order = np.zeros(0, dtype=np.int64)
            self._cursor = 0
        options = options or {}
        ep = options.get("episode") or self._next_episode()
        self.episode = ep
        obs = self.sim.reset(ep)
        self.detector.reset(
            goal_category=ep.goal_category,
            receptacle_category=ep.receptacle_category,
            instance_categories=self.sim.house.instance_categories(),
            camera=self.sim.camera,
            seed=episode_seed(ep.episode_id, self.seed_salt + int(self.np_random.integers(2**20))),
        )
        self._start, self._obs, self._steps, self._prev_action = obs.pose, obs, 0, None
        self._distance = self._geodesic(obs.pose)
        info = {"episode_id": ep.episode_id, "distance_to_goal": self._distance, "success": False}
        return self._observe(obs), info

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("ObjectNavEnv.step called before reset")
        action = Action(int(action))
        self._steps += 1
        self._prev_action = int(action)
        reward = -self.slack_reward
        success = False
        terminated = False
        if action == Action.STOP:
            terminated = True
            success = is_success(self.sim.truth, self._obs.pose, True)
            if success:
                reward += self.success_reward
            elif self.charge_remaining_slack:
                reward -= self.slack_reward * max(self.max_steps - self._steps, 0)
            obs = self._obs
        else:
            obs = self.sim.step(action)
            d = self._geodesic(obs.pose)
            if math.isfinite(d):  # off-grid / unreachable cells keep the last distance
                if math.isfinite(self._distance):
                    reward += self._distance - d
                self._distance = d
            self._obs = obs
        truncated = not terminated and self._steps >= self.max_steps
        info = {
            "episode_id": self.episode.episode_id,
            "distance_to_goal": self._distance,
            "success": bool(success),
            "collided": bool(obs.collided),
        }
        return self._observe(obs), float(reward), terminated, truncated, info

    def close(self) -> None:
        close = getattr(self.sim, "close", None)
        if callable(close):
            close()
        super().close()


def shipped_obs_spec() -> ObsSpec:
    """The observation the shipped RL policy (``polo/assets/rl/policy.zip``) was trained on,
    read from the file without loading the network."""
    from polo.rl.policy import DEFAULT_POLICY, SPEC_ATTRIBUTE, zip_data

    return ObsSpec.from_dict(dict(zip_data(DEFAULT_POLICY)[SPEC_ATTRIBUTE]))


def register() -> None:
    """Register ``polo/ObjectNav-v0`` (idempotent; ``import polo`` already did)."""
    import polo

    polo._register_env()
