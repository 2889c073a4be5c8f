"""End-to-end RL baseline: Gymnasium env, observation, PPO policy network."""

from polo.rl.env import ENV_ID, EnvParams, ObjectNavEnv, register
from polo.rl.obs import ObsSpec, build_observation

register()

__all__ = ["ENV_ID", "EnvParams", "ObjectNavEnv", "ObsSpec", "build_observation", "register"]
