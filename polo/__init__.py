"""POLo: Probable Object Location score estimation for object-goal navigation."""

__version__ = "0.1.0"
ENV_ID = "polo/ObjectNav-v0"  # the Gymnasium environment (polo.rl.env), registered on import


def _register_env() -> None:
    """Register ``polo/ObjectNav-v0`` with Gymnasium (only its name: nothing heavy is imported
    until ``gym.make`` builds it, see :func:`polo.envs.make_env`)."""
    try:
        import gymnasium as gym
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="polo.envs:make_env")


_register_env()
