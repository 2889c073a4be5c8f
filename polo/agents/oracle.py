"""``agent=oracle``: follows the ground-truth geodesic field to the nearest goal and stops.

The only agent with ground-truth access (``needs_truth``; the episode loop hands it the
EpisodeTruth explicitly). An upper bound for every metric and a check of simulator and metrics.
"""

from __future__ import annotations

from polo.errors import check_range
from polo.planning.follower import BumpMemory, choose_action
from polo.types import Action, AgentInfo, BaseAgent, CameraSpec, EpisodeTruth, Percept, Task


class OracleAgent(BaseAgent):
    needs_truth = True

    def __init__(self, *, name: str, forward_step: float, turn_deg: float):
        check_range("agent.forward_step", forward_step, 0, lo_open=True)
        check_range("agent.turn_deg", turn_deg, 0, 180, lo_open=True)
        self.name = name
        self.forward_step, self.turn_deg = forward_step, turn_deg
        self._truth: EpisodeTruth | None = None
        self.last_info: AgentInfo | None = None

    def reset(self, task: Task, camera: CameraSpec) -> None:
        self._truth = None
        self._bumps = BumpMemory(self.turn_deg)

    def set_truth(self, truth: EpisodeTruth) -> None:
        self._truth = truth

    def act(self, percept: Percept) -> Action:
        if self._truth is None:
            raise RuntimeError("OracleAgent.act called before set_truth")
        t = self._truth
        pose = percept.obs.pose
        iy, ix = t.grid.world_to_cell(pose.x, pose.y)
        if t.grid.contains(iy, ix) and t.success_region[int(iy), int(ix)]:
            self.last_info = AgentInfo(mode="stop")
            return Action.STOP
        if percept.obs.collided:
            self._bumps.record(pose)
        action, _ = choose_action(t.geodesic, t.grid, pose, step=self.forward_step,
                                  turn_deg=self.turn_deg, blocked=self._bumps.blocked(pose))
        self.last_info = AgentInfo(mode="oracle")
        return action
