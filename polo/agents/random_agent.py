"""``agent=random``: uniformly random actions; a floor for every metric."""

from __future__ import annotations

import numpy as np

from polo.errors import check_range
from polo.types import Action, AgentInfo, BaseAgent, CameraSpec, Percept, Task


class RandomAgent(BaseAgent):
    """Picks MOVE_FORWARD / TURN_LEFT / TURN_RIGHT uniformly; STOPs with ``stop_probability``."""

    def __init__(self, *, name: str, stop_probability: float, seed: int):
        check_range("agent.stop_probability", stop_probability, 0, 1)
        self.name = name
        self.stop_probability = stop_probability
        self._rng = np.random.default_rng(seed)
        self.last_info: AgentInfo | None = None

    def seed(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, task: Task, camera: CameraSpec) -> None:
        self.last_info = AgentInfo(mode="random")

    def act(self, percept: Percept) -> Action:
        if self._rng.random() < self.stop_probability:
            return Action.STOP
        return Action(int(self._rng.integers(1, 4)))
