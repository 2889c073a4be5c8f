"""The approach to a found goal (a voxel the map holds with p >= ``p_stop``, or a detected goal
point): walk to within reach of it, to a cell that has it in view where asked, and STOP."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from polo.agents.standpoint import line_of_sight, stand_point
from polo.geometry import depth_to_points
from polo.planning.follower import sample_mask
from polo.types import Action, AgentInfo, MapView, Percept, Pose

# stop_in_view: steps the walk to a stand point may take before the agent stops where it is
STAND_STEPS = 40
# approach_reach: the approach takes the wide ring unless the near one's path is at most this
# much (m) longer
APPROACH_DETOUR = 1.0
# detection_target: goal pixels at or above the score (next to a receptacle pixel) a frame needs
DETECTION_MIN_PX = 3
# ... "next to": within this many pixels of a pixel the receptacle score reaches SUPPORT_SCORE
# (the mapper's goal_support_px and goal_evidence: the object rests on the receptacle)
SUPPORT_PX, SUPPORT_SCORE = 3, 0.5
# confirm_stop: a goal pixel this confident within this distance (m) of the target confirms it;
# a target not confirmed is set aside for this many steps
CONFIRM_SCORE, CONFIRM_RADIUS, CONFIRM_HOLD = 0.5, 0.3, 150


class GoalApproach:
    """The found-goal part of :class:`polo.agents.map_base.MapAgent` (its settings and state are
    set by ``MapAgent.__init__`` and ``reset``)."""

    def _approach_step(self, percept: Percept, maps: MapView, pose: Pose) -> Action | None:
        """Approach a found goal and STOP near it: the action, or None when there is no goal to
        approach (or it was just given up) and the agent explores instead."""
        if self.detection_target is not None:
            self._see_goal(percept)
        p, xyz = maps.max_goal_probability()
        target = np.asarray(xyz, dtype=float) if p >= self.p_stop else None
        if target is None and self._det is not None:
            target = self._det
        if self.approach_guard and self._target is not None:
            if (maps.goal_probability_at(self._target) >= self.p_stop
                    or self._target is self._det):
                target = self._target
            else:
                self._target = None
        if target is not None and self.confirm_stop is not None and self._near(
                [u for u, t in self._unconfirmed if self._t - t < CONFIRM_HOLD],
                target[0], target[1], 0.5):
            target = None  # set aside unconfirmed: search on for now
            self._target = None
        if target is not None and self._near(self._rejected, target[0], target[1], 0.5):
            if target is self._det:
                self._det = None  # a detected goal the approach gave up: forget it
            if self.stop_at_rejected and math.hypot(target[0] - pose.x,
                                                    target[1] - pose.y) <= self.stop_distance:
                self.last_info = AgentInfo(mode="stop", goal_xy=(target[0], target[1]))
                return Action.STOP
            target = None
        if self.approach_guard:
            self._target = target
        if target is not None:
            dist = math.hypot(target[0] - pose.x, target[1] - pose.y)
            key = ("approach", round(target[0], 1), round(target[1], 1))
            wide = self._wide == key
            if self.stop_in_view:
                action = self._stand_and_stop(maps, pose, target, dist)
                if action is not None:
                    return action
            elif dist <= (self.approach_reach if wide else self.stop_distance):
                if self.confirm_stop is None or self._confirmed(percept, target):
                    self.last_info = AgentInfo(mode="stop", goal_xy=(target[0], target[1]))
                    return Action.STOP
                return self._confirm_step(pose, target)
            pmap, field = self._approach_field(maps, pose, key, target)
            here = self._field_at(pmap, field, pose)
            guarded = (np.isfinite(here) and self.approach_guard
                       and self._approach_stalled(here, pose, pmap, field, target))
            if np.isfinite(here) and not guarded:
                self._confirm_n = 0
                action = self._follow(pmap, field, pose)
                if action == Action.STOP:  # stuck at a local minimum short of the target
                    action = Action.TURN_LEFT
                self.last_info = AgentInfo(mode="approach", goal_xy=(target[0], target[1]),
                                           path_xy=self._path)
                return action
            if not guarded:
                self._rejected.append(target)  # cannot get there (yet): keep exploring
            self._target = None
        return None

    def _confirmed(self, percept: Percept, target: np.ndarray) -> bool:
        """``confirm_stop``: does this frame's detector score a goal pixel at or above
        :data:`CONFIRM_SCORE` within :data:`CONFIRM_RADIUS` of ``target``?"""
        det = percept.detection
        if det is None:
            return True  # nothing to confirm with: STOP as without the option
        pts = self._pixel_points(percept, np.asarray(det.s_goal) >= CONFIRM_SCORE)
        return bool((np.linalg.norm(pts - target[None, :], axis=1) <= CONFIRM_RADIUS).any())

    def _pixel_points(self, percept: Percept, mask: np.ndarray) -> np.ndarray:
        """(K, 3) world points of the ``mask`` pixels that have a depth."""
        depth = np.asarray(percept.obs.depth, dtype=float)
        mask = mask & np.isfinite(depth) & (depth > 0)
        if not mask.any():
            return np.zeros((0, 3))
        return depth_to_points(depth, percept.obs.pose, self.camera)[mask]

    def _confirm_step(self, pose: Pose, target: np.ndarray) -> Action | None:
        """``confirm_stop``, within reach and not confirmed this frame: turn to face the target
        (alternating about it once facing), or after ``confirm_stop`` such frames set it aside
        and explore (None)."""
        self._confirm_n += 1
        if self._confirm_n > self.confirm_stop:
            self._unconfirmed.append((np.asarray(target, dtype=float), self._t))
            self._confirm_n = 0
            self._target = None
            return None
        bearing = math.atan2(target[1] - pose.y, target[0] - pose.x)
        off = math.remainder(bearing - pose.yaw, 2 * math.pi)
        if abs(off) > math.radians(self.turn_deg) / 2:
            action = Action.TURN_LEFT if off > 0 else Action.TURN_RIGHT
        else:  # facing it: look again from a slightly different heading each frame
            action = Action.TURN_LEFT if self._confirm_n % 2 else Action.TURN_RIGHT
        self.last_info = AgentInfo(mode="confirm", goal_xy=(target[0], target[1]))
        return action

    def _stand_and_stop(self, maps, pose: Pose, target: np.ndarray, dist: float):
        """``stop_in_view``: STOP, walk toward the stand point, or None (approach as usual)."""
        s = self._stand
        if s is not None and math.hypot(s[2] - target[0], s[3] - target[1]) > 0.3:
            s = self._stand = None  # another target
        if s is None:
            if dist > self.stop_distance:
                return None
            stand = self._stand_point(maps, pose, target)
            if stand is None:  # in view from here (or nowhere near): stop as usual
                self.last_info = AgentInfo(mode="stop", goal_xy=(target[0], target[1]))
                return Action.STOP
            s = self._stand = (*stand, float(target[0]), float(target[1]), self._t)
        reached = math.hypot(s[0] - pose.x, s[1] - pose.y) <= self.goal_reached
        if not reached and self._t - s[4] <= STAND_STEPS:
            key = ("stand", round(s[0], 2), round(s[1], 2))
            pmap, field = self._field(maps, pose, key, s[:2], self.goal_reached)
            if np.isfinite(self._field_at(pmap, field, pose)):
                action = self._follow(pmap, field, pose)
                if action != Action.STOP:
                    self.last_info = AgentInfo(mode="approach", goal_xy=(s[0], s[1]),
                                               path_xy=self._path)
                    return action
        self.last_info = AgentInfo(mode="stop", goal_xy=(target[0], target[1]))
        return Action.STOP  # there, out of time, or no way there: stop where it is

    def _stand_point(self, maps, pose: Pose, target: np.ndarray):
        """None when the map has ``target`` in view from the robot's camera, else the nearest
        cell within 0.9 x stop_distance of it that has (None too when there is none)."""
        crop = int(math.ceil(2 * (self.stop_distance + 0.3) / 0.1))
        grid = maps.scoring_grid(float(target[0]), float(target[1]), crop)
        eye = float(self.camera.mount_height)
        if line_of_sight(grid, [[pose.x, pose.y, eye]], target)[0]:
            return None
        pmap = self._planning_map(maps, pose)
        return stand_point(grid, lambda x, y: sample_mask(pmap.free, pmap.grid, x, y),
                           (pose.x, pose.y), target, eye, 0.9 * self.stop_distance)

    def _see_goal(self, percept: Percept) -> None:
        """``detection_target``: remember the 3D median of this frame's confident goal pixels
        next to a receptacle pixel as the detected goal (kept until one 0.5 m away replaces it)."""
        det = percept.detection
        if det is None:
            return
        goal = np.asarray(det.s_goal) >= self.detection_target
        if goal.sum() < DETECTION_MIN_PX:
            return
        k = 2 * SUPPORT_PX + 1
        goal &= ndimage.maximum_filter(np.asarray(det.s_recp), size=k, mode="constant") \
            >= SUPPORT_SCORE
        pts = self._pixel_points(percept, goal)
        if len(pts) < DETECTION_MIN_PX:
            return
        point = np.median(pts, axis=0)
        if self._det is None or math.hypot(*(point[:2] - self._det[:2])) > 0.5:
            self._det = point

    def _approach_field(self, maps, pose, key, target):
        """The distance field of the approach to ``target``: to within 0.9 x stop_distance of
        it, or with ``approach_reach`` to the wide ring when that path is the near one's
        (unreachable, or :data:`APPROACH_DETOUR` m longer); sets ``self._wide``."""
        near = self.stop_distance * 0.9
        cached = self._cached(key)
        if cached is not None:
            return cached
        goal_xy = np.asarray(target[:2], dtype=float).reshape(1, 2)
        pmap = self._planning_map(maps, pose, extra=goal_xy)
        rings = (near,) if self.approach_reach is None else (
            near, self.approach_reach - self.planner.resolution)
        fields = [self.planner.distance_field(pmap, self._approach_sources(maps, pmap, goal_xy, r))
                  for r in rings]
        wide = False
        if len(fields) == 2:
            here = [self._field_at(pmap, f, pose) for f in fields]
            wide = bool(np.isfinite(here[1]) and not here[0] <= here[1] + APPROACH_DETOUR)
            self._wide = key if wide else None
        return self._keep(key, pose, pmap, fields[int(wide)])

    def _approach_sources(self, maps, pmap, goal_xy, radius: float) -> np.ndarray:
        """The planning cells within ``radius`` of the target; with ``approach_sources`` =
        ``explored`` only those whose centre the map has explored, where there are any."""
        ring = self.planner.sources_near(pmap, goal_xy, radius)
        if self.approach_sources == "any":
            return ring
        explored, egrid = maps.explored_2d()
        g = pmap.grid
        xs, ys = np.broadcast_arrays(*g.cell_to_world(np.arange(g.ny)[:, None],
                                                      np.arange(g.nx)[None, :]))
        known = ring & sample_mask(np.asarray(explored, dtype=bool), egrid, xs, ys)
        return known if known.any() else ring
