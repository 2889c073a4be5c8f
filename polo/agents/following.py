"""Following a distance field on the planning map: the planning map with the collision memory
(bumps), the cached distance field to a goal, and the action that descends it."""

from __future__ import annotations

import math

import numpy as np

from polo.planning.follower import choose_action, sample_field
from polo.planning.planner import PlanningMap, descend_path
from polo.types import Action, MapView, Pose


class FieldFollowing:
    """The planning and following part of :class:`polo.agents.map_base.MapAgent` (its planner,
    motion and caches are set by ``MapAgent.__init__`` and ``reset``)."""

    def _planning_map(self, maps: MapView, pose: Pose, extra=None) -> PlanningMap:
        nav, nav_grid = maps.navigable_2d()
        explored, _ = maps.explored_2d()
        bumps = np.asarray(self._bumps, dtype=float).reshape(-1, 2)
        return self.planner.planning_map(nav, nav_grid, explored, pose, extra_points=extra,
                                         bumps=bumps)

    def _record_bump(self, pose: Pose) -> None:
        self._bump_memory.record(pose)
        d = self.planner.robot_radius + 0.05
        self._bumps.append((pose.x + d * math.cos(pose.yaw), pose.y + d * math.sin(pose.yaw)))

    def _follow(self, pmap: PlanningMap, field: np.ndarray, pose: Pose) -> Action:
        # escape local minima of the sampled field by moving on; after repeated trouble around
        # one goal, drop it (see act)
        clearance = None if pmap.fine_free is None else (pmap.fine_free, pmap.fine_grid)
        action, _ = choose_action(field, pmap.grid, pose, step=self.forward_step,
                                  turn_deg=self.turn_deg,
                                  blocked=self._bump_memory.blocked(pose), escape=True,
                                  clearance=clearance)
        return action

    @staticmethod
    def _near(points: list[np.ndarray], x, y, radius: float) -> np.ndarray:
        """Mask of (x, y) within ``radius`` (m, horizontal) of any of ``points``."""
        near = np.zeros(np.shape(x), dtype=bool)
        for p in points[-20:]:  # a handful of remembered points
            near |= np.hypot(np.asarray(x) - p[0], np.asarray(y) - p[1]) < radius
        return near

    def _field(self, maps, pose, key, goal_xy, radius, pmap=None):
        """Distance field to ``goal_xy``, cached for ``field_every`` steps per goal."""
        cached = self._cached(key)
        if cached is not None:
            return cached
        goal_xy = np.asarray(goal_xy, dtype=float).reshape(1, 2)
        if pmap is None:
            pmap = self._planning_map(maps, pose, extra=goal_xy)
        field = self.planner.distance_field(pmap, self.planner.sources_near(pmap, goal_xy, radius))
        return self._keep(key, pose, pmap, field)

    def _cached(self, key):
        """The cached (planning map, field) of ``key`` while younger than ``field_every``."""
        c = self._cache
        if c is not None and c[0] == key and self._t - c[1] < self.field_every:
            return c[2], c[3]
        return None

    def _keep(self, key, pose, pmap, field):
        """Cache ``field`` under ``key`` and set the displayed path; return (pmap, field)."""
        self._cache = (key, self._t, pmap, field)
        self._path = descend_path(field, pmap.grid, pose.x, pose.y)
        return pmap, field

    @staticmethod
    def _field_at(pmap: PlanningMap, field: np.ndarray, pose: Pose) -> float:
        return float(sample_field(field, pmap.grid, np.array([pose.x]), np.array([pose.y]))[0])

    def _robot_cell(self, pmap: PlanningMap, pose: Pose) -> np.ndarray:
        src = np.zeros(pmap.grid.shape, dtype=bool)
        iy, ix = pmap.grid.world_to_cell(pose.x, pose.y)
        if pmap.grid.contains(iy, ix):
            src[int(iy), int(ix)] = True
        return src
