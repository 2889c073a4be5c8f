"""The progress watchdogs of a map agent: a goal whose path cost stops dropping is dropped (and
its passage blocked), and the approach to a found goal that keeps stalling is given up."""

from __future__ import annotations

import math

import numpy as np

from polo.planning.planner import PlanningMap, descend_path
from polo.types import Pose

# approach_guard: blocked passages on the way to one found goal before it is rejected
APPROACH_BLOCKS = 3


class ProgressWatch:
    """Path-cost progress toward one goal: stalled once the cost at the robot has not dropped by
    ``drop`` within ``steps`` steps; ``where`` is where the robot was at its best. The watchdog
    of exploration goals (:meth:`Watchdog._no_progress`) and of ``approach_guard``."""

    def __init__(self, drop: float, steps: int):
        self.drop, self.steps = drop, steps
        self.reset()

    def reset(self) -> None:
        self.best, self.since, self.where = math.inf, 0, None

    def stalled(self, here: float, pose: Pose) -> bool:
        if here < self.best - self.drop:
            self.best, self.since, self.where = here, 0, (pose.x, pose.y)
            return False
        self.since += 1
        return self.since >= self.steps


class Watchdog:
    """The watchdogs of :class:`polo.agents.map_base.MapAgent` (its goal, bumps and watches are
    set by ``MapAgent.reset``)."""

    def _no_progress(self, here: float, pose: Pose, pmap: PlanningMap,
                     field: np.ndarray) -> bool:
        """Progress watchdog: a goal whose path cost has not dropped by ``progress_distance``
        within ``progress_steps`` steps (a passage the follower cannot take, a map artefact) is
        dropped and avoided from then on; with ``block_stalled_passage`` the passage is blocked
        too (:meth:`_block_passage`). ``here``: the goal field at the robot."""
        if not self._progress.stalled(here, pose):
            return False
        self._bad_goals.append(self._goal.copy())
        if self.block_stalled_passage:
            self._block_passage(self._progress.where or (pose.x, pose.y), pmap, field)
        self._goal = None
        return True

    def _approach_stalled(self, here: float, pose: Pose, pmap: PlanningMap, field: np.ndarray,
                          target: np.ndarray) -> bool:
        """``approach_guard``'s watchdog of the approach to a found goal: when the path cost has
        not dropped by ``progress_distance`` within ``progress_steps`` steps, block the passage
        the robot is stuck at (the planner routes around it); after :data:`APPROACH_BLOCKS`
        blocked passages for one target, reject the target (True: explore instead)."""
        key = (round(float(target[0]), 1), round(float(target[1]), 1))
        if key != self._approach_key:
            self._approach.reset()
            self._approach_key, self._approach_blocks = key, 0
        if not self._approach.stalled(here, pose):
            return False
        self._approach_blocks += 1
        if self._approach_blocks > APPROACH_BLOCKS:
            self._rejected.append(np.asarray(target, dtype=float))
            self._approach.reset()
            self._approach_key, self._approach_blocks = None, 0
            return True
        self._block_passage(self._approach.where or (pose.x, pose.y), pmap, field)
        self._approach.reset()
        return False

    def _block_passage(self, xy, pmap: PlanningMap, field: np.ndarray) -> None:
        """Block the planned path just beyond ``xy`` (the closest point to the dropped goal the
        robot reached): the first waypoint more than one forward step from it becomes a bump,
        an obstacle of the planning map from then on."""
        path = descend_path(field, pmap.grid, float(xy[0]), float(xy[1]))
        if len(path) < 2:
            return
        d = np.hypot(path[:, 0] - xy[0], path[:, 1] - xy[1])
        ahead = np.nonzero(d > self.forward_step)[0]
        if len(ahead) == 0:
            return
        self._bumps.append((float(path[ahead[0], 0]), float(path[ahead[0], 1])))
        self._blocked_passages += 1
        self._cache = None

    def _near_bad_goal(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self._near(self._bad_goals, x, y, self.bad_goal_radius)
