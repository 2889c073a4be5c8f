"""End-to-end RL baseline: Gymnasium env, observation, PPO policy network."""

from polo import ENV_ID
from polo.rl.env import EnvParams, ObjectNavEnv, register
from polo.rl.obs import ObsSpec, build_observation

register()

__all__ = ["ENV_ID", "EnvParams", "ObjectNavEnv", "ObsSpec", "build_observation", "register"]
