"""Map-based agents: every scorer agent of the paper (POLo, POLo-R, POLo-2D, POLoNet, Max
Coverage, Max Object Probability) and frontier-based exploration (FBE).

Shared behaviour:
  * explore: every ``replan_every`` steps, or when the goal is reached or becomes unreachable,
    pick a new goal cell (argmax of the scorer over reachable candidate cells, or the nearest
    frontier cluster for FBE) and follow the geodesic field toward it; with ``lazy_rescore``
    a goal reached between full scorings is replaced lazily (the best cached candidates of the
    last full scoring, re-scored on the current map);
  * approach: once the probability map holds a goal voxel with p >= ``p_stop``, navigate to
    within ``stop_distance`` of it and STOP.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from polo.agents.standpoint import line_of_sight, stand_point
from polo.errors import ConfigError, check_choice, check_range
from polo.geometry import depth_to_points
from polo.planning.follower import BumpMemory, choose_action, sample_field, sample_mask
from polo.planning.planner import GeodesicPlanner, PlanningMap, descend_path
from polo.scoring.polo import combine_sums
from polo.types import Action, AgentInfo, CameraSpec, MapView, Percept, Pose, Scorer, Task

# approach_guard: blocked passages on the way to one found goal before it is rejected
APPROACH_BLOCKS = 3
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


class _ProgressWatch:
    """Path-cost progress toward one goal: stalled once the cost at the robot has not dropped by
    ``drop`` within ``steps`` steps; ``where`` is where the robot was at its best. The watchdog
    of exploration goals (:meth:`MapAgent._no_progress`) and of ``approach_guard``."""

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


class MapAgent:
    """Base class: approach-and-stop logic, planning, collision memory; subclasses pick goals.

    Args:
        name: agent name written into results.
        planner: the geodesic planner.
        replan_every: steps between goal re-selection (K).
        p_stop: probability at which a goal voxel counts as found.
        stop_distance: STOP when this close (m, horizontal) to the found goal voxel.
        goal_reached: a navigation goal counts as reached within this distance (m).
        forward_step, turn_deg: the robot's motion (for lookahead).
        lambda_: path-cost decay of scores (exp(-lambda d_z)).
        field_every: steps a distance field is reused before re-planning on the updated map.
        progress_steps, progress_distance: the progress watchdog (:meth:`_no_progress`).
        bad_goal_radius: candidates this close to a goal the watchdog dropped are not goals.
        block_stalled_passage: when the watchdog drops a goal, also block (as a bump) the planned
            path one step beyond the closest point the robot reached, so that the planner stops
            routing every later goal through a gap the follower cannot take (False: protocol
            v1, the goal alone is dropped).
        look_around: ``none`` (protocol v1: turn only before giving up), ``start`` (a full
            turn in place at the start) or ``goals`` (at the start and on reaching each goal), as
            the authors' agent looks around.
        approach_guard: keep approaching the found voxel while its p stays >= p_stop (False:
            always the map's most probable voxel).
        stop_at_rejected: STOP within ``stop_distance`` of a found goal also after its approach
            was given up (rejected); False (protocol v1): a rejected goal is ignored.
        stop_in_view: within ``stop_distance`` of the found voxel, STOP only if the line from
            the camera to it crosses no occupied voxel of the map; else walk to the nearest
            cell within reach that has it in view first (False: STOP at once).
        approach_reach: when set (m), the approach to a found goal also plans to the cells
            within this reach of it (less one planning cell) and follows that path when the one
            to within 0.9 x ``stop_distance`` is unreachable or more than
            :data:`APPROACH_DETOUR` m longer, then STOPs within ``approach_reach``: a cup
            on a 0.6 m deep counter against a wall is 0.7 m from the nearest cell the robot
            fits in, so the near ring holds almost no free cell (None: the near ring only).
        detection_target: when set (a score in (0, 1]), a frame whose detector scores at least
            :data:`DETECTION_MIN_PX` goal pixels next to the receptacle this high makes their
            3D median a found goal, as a voxel with p >= ``p_stop`` is (the robot approaches and
            STOPs there) even where the map's probability has not risen that far (None: the
            map alone decides).
    """

    uses_maps = True
    uses_beta = False  # FBE: nearest frontier; ScorerAgent asks its scorer

    def __init__(
        self,
        *,
        name: str,
        planner: GeodesicPlanner,
        replan_every: int,
        p_stop: float,
        stop_distance: float,
        goal_reached: float,
        forward_step: float,
        turn_deg: float,
        lambda_: float,
        field_every: int,
        seed: int,
        progress_steps: int = 15,
        progress_distance: float = 0.2,
        bad_goal_radius: float = 1.0,
        block_stalled_passage: bool,
        look_around: str,
        approach_guard: bool,
        stop_at_rejected: bool,
        stop_in_view: bool,
        approach_reach: float | None,
        detection_target: float | None,
    ):
        check_range("agent.replan_every", replan_every, 1)
        check_range("agent.p_stop", p_stop, 0, 1, lo_open=True)
        check_range("agent.stop_distance", stop_distance, 0, lo_open=True)
        check_range("agent.goal_reached", goal_reached, 0, lo_open=True)
        check_range("agent.forward_step", forward_step, 0, lo_open=True)
        check_range("agent.turn_deg", turn_deg, 0, 180, lo_open=True)
        check_range("agent.lambda_", lambda_, 0)
        check_range("agent.field_every", field_every, 1)
        check_range("agent.progress_steps", progress_steps, 1)
        check_range("agent.progress_distance", progress_distance, 0)
        check_range("agent.bad_goal_radius", bad_goal_radius, 0)
        if approach_reach is not None:
            check_range("agent.approach_reach", approach_reach, stop_distance, 5.0)
        if detection_target is not None:
            check_range("agent.detection_target", detection_target, 0, 1, lo_open=True)
        self.name = name
        self.planner = planner
        self.replan_every = replan_every
        self.p_stop = p_stop
        self.stop_distance = stop_distance
        self.goal_reached = goal_reached
        self.forward_step = forward_step
        self.turn_deg = turn_deg
        self.lambda_ = lambda_
        self.field_every = field_every
        self.progress_steps = progress_steps
        self.progress_distance = progress_distance
        self.bad_goal_radius = bad_goal_radius
        self.block_stalled_passage = bool(block_stalled_passage)
        # keep approaching the found goal voxel while its p stays >= p_stop, instead of always
        # the map's most probable voxel (two near-certain voxels took turns as the target and
        # the robot stepped back and forth between them for 650 steps: docs/search.md)
        self.approach_guard = bool(approach_guard)
        # a found goal the agent could not approach (rejected) still ends the episode when the
        # robot comes within stop_distance of it (it walked past a found bowl at 0.6 m for 900
        # steps: docs/search.md)
        self.stop_at_rejected = bool(stop_at_rejected)
        # STOP only where the map has the found voxel in view: else walk to the nearest cell
        # within stop_distance that has it (polo.agents.standpoint)
        self.stop_in_view = bool(stop_in_view)
        self.approach_reach = None if approach_reach is None else float(approach_reach)
        self.detection_target = None if detection_target is None else float(detection_target)
        check_choice("agent.look_around", look_around, ("none", "start", "goals"))
        self.look_around = look_around
        self._full_turn = int(round(360.0 / turn_deg))
        self._rng = np.random.default_rng(seed)
        self.last_info: AgentInfo | None = None

    def seed(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, task: Task, camera: CameraSpec) -> None:
        self.task = task
        self.camera = camera
        self._t = 0
        self._goal: np.ndarray | None = None  # current navigation goal (x, y)
        self._goal_t = -(10**9)
        self._bumps: list[tuple[float, float]] = []
        self._bump_memory = BumpMemory(self.turn_deg)
        self._rejected: list[np.ndarray] = []  # found targets that proved unreachable
        self._target: np.ndarray | None = None
        self._info_extra: dict = {}
        self._idle = 0
        self._cache = None
        self._path: np.ndarray | None = None
        self._bad_goals: list[np.ndarray] = []
        self._progress = _ProgressWatch(self.progress_distance, self.progress_steps)
        self._blocked_passages = 0
        # approach_guard's watchdog: progress toward the found target, which target, its blocks
        self._approach = _ProgressWatch(self.progress_distance, self.progress_steps)
        self._approach_key: tuple | None = None
        self._approach_blocks = 0
        self._stand: tuple | None = None  # stop_in_view: (stand x, y, target x, y, since step)
        self._wide: tuple | None = None  # approach_reach: the target approached on the wide ring
        self._det: np.ndarray | None = None  # detection_target: the detected goal point (x, y, z)
        self._selection: dict | None = None  # how the last goal was chosen (AgentInfo.selection)
        self._look = self._full_turn if self.look_around != "none" else 0  # turns left to make

    # ---------------------------------------------------------------- helpers -----------------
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

    # ---------------------------------------------------------------- main loop ---------------
    def act(self, percept: Percept) -> Action:
        maps = percept.maps
        if maps is None:
            raise RuntimeError(f"{self.name} needs maps (uses_maps=True) but got none")
        obs = percept.obs
        pose = obs.pose
        self._t += 1
        if obs.collided:
            self._record_bump(pose)
            self._cache = None  # the world disagreed with the map: re-plan now

        # 1. a found goal: approach and stop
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
                self.last_info = AgentInfo(mode="stop", goal_xy=(target[0], target[1]))
                return Action.STOP
            pmap, field = self._approach_field(maps, pose, key, target)
            here = self._field_at(pmap, field, pose)
            guarded = (np.isfinite(here) and self.approach_guard
                       and self._approach_stalled(here, pose, pmap, field, target))
            if np.isfinite(here) and not guarded:
                action = self._follow(pmap, field, pose)
                if action == Action.STOP:  # stuck at a local minimum short of the target
                    action = Action.TURN_LEFT
                self.last_info = AgentInfo(mode="approach", goal_xy=(target[0], target[1]),
                                           path_xy=self._path)
                return action
            if not guarded:
                self._rejected.append(target)  # cannot get there (yet): keep exploring
            self._target = None

        # 2. look around (a full turn in place) where the protocol says so
        if self._look > 0:
            self._look -= 1
            self.last_info = AgentInfo(mode="look_around", **self._info_extra)
            return Action.TURN_LEFT
        if self.look_around == "goals" and self._goal is not None and math.hypot(
                self._goal[0] - pose.x, self._goal[1] - pose.y) <= self.goal_reached:
            self._goal = None
            self._look = self._full_turn - 1
            self.last_info = AgentInfo(mode="look_around", **self._info_extra)
            return Action.TURN_LEFT

        # 3. explore toward the current goal; re-select every K steps or when reached/blocked
        need_new = (
            self._goal is None
            or self._t - self._goal_t >= self.replan_every
            or math.hypot(self._goal[0] - pose.x, self._goal[1] - pose.y) <= self.goal_reached
        )
        radius = max(self.planner.resolution * 0.75, self.goal_reached)
        if not need_new:
            key = ("explore", float(self._goal[0]), float(self._goal[1]))
            pmap, field = self._field(maps, pose, key, self._goal, radius)
            here = self._field_at(pmap, field, pose)
            need_new = not np.isfinite(here) or self._no_progress(here, pose, pmap, field)
        selection = None
        if need_new:
            pmap = self._planning_map(maps, pose)
            from_robot = self.planner.distance_field(pmap, self._robot_cell(pmap, pose))
            goal = self.select_goal(maps, pose, pmap, from_robot)
            self._goal_t = self._t
            if goal is None:
                # nothing to go to: look around (a full turn) before giving up
                self._goal = None
                self._idle += 1
                n_turns = int(round(360.0 / self.turn_deg))
                if self._idle > n_turns + 1:
                    self.last_info = AgentInfo(mode="done", **self._info_extra)
                    return Action.STOP
                self.last_info = AgentInfo(mode="look_around", **self._info_extra)
                return Action.TURN_LEFT
            self._idle = 0
            self._goal = np.asarray(goal, dtype=float)
            selection = {"goal": [round(float(goal[0]), 3), round(float(goal[1]), 3)],
                         "path_cost": round(self._field_at(pmap, from_robot, Pose(
                             float(goal[0]), float(goal[1]), 0.0)), 3),
                         **(self._selection or {"kind": "frontier"})}
            self._selection = None
            self._progress.reset()
            key = ("explore", float(self._goal[0]), float(self._goal[1]))
            pmap, field = self._field(maps, pose, key, self._goal, radius, pmap=pmap)
        action = self._follow(pmap, field, pose)
        if action == Action.STOP:  # goal reached between replans
            self._goal = None
            action = Action.TURN_LEFT
        self.last_info = AgentInfo(mode="explore", goal_xy=(self._goal[0], self._goal[1])
                                   if self._goal is not None else None, path_xy=self._path,
                                   selection=selection if need_new else None,
                                   **self._info_extra)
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
        depth = np.asarray(percept.obs.depth, dtype=float)
        goal &= np.isfinite(depth) & (depth > 0)
        if goal.sum() < DETECTION_MIN_PX:
            return
        point = np.median(depth_to_points(depth, percept.obs.pose, self.camera)[goal], axis=0)
        if self._det is None or math.hypot(*(point[:2] - self._det[:2])) > 0.5:
            self._det = point

    def _approach_field(self, maps, pose, key, target):
        """The distance field of the approach to ``target``: to within 0.9 x stop_distance of
        it, or with ``approach_reach`` to the wide ring when that path is the near one's
        (unreachable, or :data:`APPROACH_DETOUR` m longer); sets ``self._wide``."""
        near = self.stop_distance * 0.9
        if self.approach_reach is None:
            return self._field(maps, pose, key, target[:2], near)
        cached = self._cached(key)
        if cached is not None:
            return cached
        goal_xy = np.asarray(target[:2], dtype=float).reshape(1, 2)
        pmap = self._planning_map(maps, pose, extra=goal_xy)
        far = self.approach_reach - self.planner.resolution
        fields = [self.planner.distance_field(pmap, self.planner.sources_near(pmap, goal_xy, r))
                  for r in (near, far)]
        here = [self._field_at(pmap, f, pose) for f in fields]
        wide = bool(np.isfinite(here[1]) and not here[0] <= here[1] + APPROACH_DETOUR)
        self._wide = key if wide else None
        return self._keep(key, pose, pmap, fields[int(wide)])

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

    @staticmethod
    def _field_at(pmap: PlanningMap, field: np.ndarray, pose: Pose) -> float:
        return float(sample_field(field, pmap.grid, np.array([pose.x]), np.array([pose.y]))[0])

    def _robot_cell(self, pmap: PlanningMap, pose: Pose) -> np.ndarray:
        src = np.zeros(pmap.grid.shape, dtype=bool)
        iy, ix = pmap.grid.world_to_cell(pose.x, pose.y)
        if pmap.grid.contains(iy, ix):
            src[int(iy), int(ix)] = True
        return src

    def select_goal(self, maps: MapView, pose: Pose, pmap: PlanningMap,
                    from_robot: np.ndarray) -> tuple[float, float] | None:
        raise NotImplementedError


class ScorerAgent(MapAgent):
    """Goal = argmax over reachable candidate cells of a scorer (POLo, POLo-R, POLo-2D, POLoNet,
    Max Coverage, Max Object Probability). Candidates are explored, traversable cells of the
    10 cm scoring grid around the agent; POLo-R style scorers (``scorer.select_candidates``) sample
    that many uniformly."""

    @property
    def uses_beta(self) -> bool:
        """Whether beta changes the goal: the scorer's (its second sum can be non-zero)."""
        return bool(self.scorer.uses_beta)

    def __init__(self, *, scorer, beta: float, grid_size: int, min_goal_distance: float,
                 switch_margin: float, lazy_rescore: int, spent_gain: float | None,
                 spent_radius: float, **kwargs):
        super().__init__(**kwargs)
        if spent_gain is not None:
            check_range("agent.spent_gain", spent_gain, 0, lo_open=True)
        check_range("agent.spent_radius", spent_radius, 0)
        # a goal reached whose visit (the walk there and the look around) added less explored
        # area than this (m^2) is spent: candidates within spent_radius of it are not goals from
        # then on. None: off (goals the score keeps predicting gain at are chosen again and again)
        self.spent_gain = None if spent_gain is None else float(spent_gain)
        self.spent_radius = float(spent_radius)
        check_range("agent.beta", beta, 0)
        check_range("agent.grid_size", grid_size, 8)
        check_range("agent.switch_margin", switch_margin, 0)
        check_range("agent.lazy_rescore", lazy_rescore, 0)
        if not isinstance(scorer, Scorer):
            raise ConfigError("agent.scorer", f"{type(scorer).__name__} is not a scorer (it needs "
                              "select_candidates(mask, rng) and sums(grid, candidates))")
        self.scorer = scorer
        self.beta = beta
        self.grid_size = grid_size
        self.min_goal_distance = min_goal_distance
        # hysteresis: the current goal (always re-scored) is kept unless a new candidate beats it
        # by this fraction; without it sampled candidates (POLo-R) make goals flip back and forth
        self.switch_margin = switch_margin
        # lazy greedy between full scorings: a goal reached (or abandoned) less than
        # replan_every steps after the last full scoring re-scores only this many of its best
        # candidates -- their stale sums re-weighted by the current path costs -- on the current
        # map (0 = every selection is a full scoring)
        self.lazy_rescore = int(lazy_rescore)

    def reset(self, task: Task, camera: CameraSpec) -> None:
        super().reset(task, camera)
        self._scored = None  # last full scoring: (t, world x, world y, explore, exploit)
        self._spent: list[np.ndarray] = []
        self._visit: tuple[np.ndarray, float] | None = None  # (last goal, explored m^2 then)

    @staticmethod
    def _explored_m2(maps) -> float:
        explored, g = maps.explored_2d()
        return float(np.count_nonzero(explored)) * g.resolution ** 2

    def _spend(self, maps, pose: Pose) -> float:
        """``spent_gain``: the last goal, if the robot reached it and its visit added less
        explored area than ``spent_gain``, joins the spent goals; the explored area now (m^2)."""
        area = self._explored_m2(maps)
        if self._visit is not None:
            goal, before = self._visit
            reached = math.hypot(goal[0] - pose.x, goal[1] - pose.y) <= max(self.goal_reached,
                                                                              0.5)
            if reached and area - before < self.spent_gain:
                self._spent.append(goal)
        self._visit = None
        return area

    def _combine(self, explore, exploit, path_cost):
        """eq. 3 with this agent's beta and lambda (every scorer's ``score``; the one-sum
        baselines return zeros as the second sum)."""
        return combine_sums(explore, exploit, path_cost, self.beta, self.lambda_)

    def _lazy_goal(self, grid, ok, cost):
        """The goal from the still-valid candidates of the last full scoring, re-scored on the
        current map ``lazy_rescore`` at a time, best stale score first; None (a full scoring
        follows) when none is valid or the test below fails within its budget."""
        _, wx, wy, e_old, x_old = self._scored
        g = grid.grid
        cy, cx = g.world_to_cell(wx, wy)
        inside = g.contains(cy, cx)
        valid = np.zeros(len(wx), bool)
        valid[inside] = ok[cy[inside], cx[inside]]
        idx = np.nonzero(valid)[0]
        if len(idx) == 0:
            return None
        cells = np.stack([cy[idx], cx[idx]], axis=1)
        cost_c = cost[cells[:, 0], cells[:, 1]]
        stale = self._combine(e_old[idx], x_old[idx], cost_c)
        order = np.argsort(-stale, kind="stable")
        # lazy greedy: exploring mostly lowers the sums, so a stale score bounds the fresh one;
        # re-score the best stale candidates in batches until the best fresh score beats every
        # stale score left, within a budget of a quarter of them (else a full scoring follows)
        budget = max(self.lazy_rescore, len(order) // 4)
        best_score, best_cell, done = -np.inf, None, 0
        best_sums = (math.nan, math.nan)
        while done < min(budget, len(order)):
            top = order[done: done + self.lazy_rescore]
            done += len(top)
            e, x = self.scorer.sums(grid, cells[top])
            e_old[idx[top]], x_old[idx[top]] = e, x  # fresher sums for the next lazy pick
            scores = self._combine(e, x, cost_c[top])
            if np.isfinite(scores).any() and np.nanmax(scores) > best_score:
                k = int(np.nanargmax(scores))
                best_score, best_cell = float(scores[k]), cells[top[k]]
                best_sums = (float(e[k]), float(x[k]))
            if done >= len(order) or best_score >= stale[order[done]]:
                break
        else:
            return None
        if best_cell is None or best_score <= 0:
            return None
        self._selection = {"kind": "lazy", "explore": best_sums[0], "exploit": best_sums[1],
                           "score": best_score, "candidates": int(done)}
        bx, by = g.cell_to_world(best_cell[0], best_cell[1])
        return float(bx), float(by)

    def select_goal(self, maps, pose, pmap, from_robot):
        if self.spent_gain is None:
            return self._select_goal(maps, pose, pmap, from_robot)
        area = self._spend(maps, pose)
        goal = self._select_goal(maps, pose, pmap, from_robot)
        if goal is not None:
            self._visit = (np.asarray(goal, dtype=float), area)
        return goal

    def _select_goal(self, maps, pose, pmap, from_robot):
        grid = maps.scoring_grid(pose.x, pose.y, self.grid_size)
        g = grid.grid
        explored, egrid = maps.explored_2d()
        # candidate cells: centres explored, traversable and reachable on the planning map
        iy, ix = np.mgrid[: g.ny, : g.nx]
        cx, cy = g.cell_to_world(iy, ix)
        cost = sample_field(from_robot, pmap.grid, cx, cy)
        ey, ex = egrid.world_to_cell(cx, cy)
        inside = egrid.contains(ey, ex)
        seen = np.zeros_like(inside)
        seen[inside] = explored[ey[inside], ex[inside]]
        ok = np.isfinite(cost) & seen & (np.hypot(cx - pose.x, cy - pose.y)
                                         >= self.min_goal_distance) & ~self._near_bad_goal(cx, cy)
        if self._spent:
            ok &= ~self._near(self._spent, cx, cy, self.spent_radius)
        if (self.lazy_rescore and self._scored is not None
                and self._t - self._scored[0] < self.replan_every):
            goal = self._lazy_goal(grid, ok, cost)
            if goal is not None:
                return goal
        # the scorer decides which cells it scores (all, or a POLo-R style random subset)
        cand = self.scorer.select_candidates(ok, self._rng)
        if len(cand) == 0:
            return None
        current = -1
        if self._goal is not None:  # re-score the current goal if it is still a valid candidate
            gy, gx = g.world_to_cell(self._goal[0], self._goal[1])
            if g.contains(gy, gx) and ok[int(gy), int(gx)]:
                hit = np.nonzero((cand[:, 0] == gy) & (cand[:, 1] == gx))[0]
                if len(hit):
                    current = int(hit[0])
                else:
                    cand = np.vstack([cand, [[int(gy), int(gx)]]])
                    current = len(cand) - 1
        path_cost = cost[cand[:, 0], cand[:, 1]]
        explore, exploit = self.scorer.sums(grid, cand)
        scores = self._combine(explore, exploit, path_cost)
        wx, wy = g.cell_to_world(cand[:, 0], cand[:, 1])
        self._scored = (self._t, np.asarray(wx, float), np.asarray(wy, float),
                        np.array(explore, np.float64), np.array(exploit, np.float64))
        heat = np.full(g.shape, np.nan, dtype=np.float32)
        heat[cand[:, 0], cand[:, 1]] = scores
        self._info_extra = {"score_map": heat, "score_grid": g}
        kind = "full"
        if not np.isfinite(scores).any() or np.nanmax(scores) <= 0:
            # nothing left to gain: head for the farthest reachable explored cell
            best = int(np.argmax(path_cost))
            kind = "fallback"
        else:
            best = int(np.nanargmax(scores))
            if current >= 0 and best != current and np.isfinite(scores[current]) and \
                    scores[best] < (1.0 + self.switch_margin) * scores[current]:
                best = current
        self._selection = {"kind": kind, "explore": float(explore[best]),
                           "exploit": float(exploit[best]), "score": float(scores[best]),
                           "candidates": int(len(cand)), "kept": bool(best == current)}
        bx, by = g.cell_to_world(cand[best, 0], cand[best, 1])
        return float(bx), float(by)


class FrontierAgent(MapAgent):
    """Frontier-based exploration: nearest (geodesic) frontier cluster of at least
    ``min_frontier_cells`` cells; then the shared approach-on-detection behaviour."""

    def __init__(self, *, min_frontier_cells: int, min_frontier_distance: float, **kwargs):
        super().__init__(**kwargs)
        check_range("agent.min_frontier_cells", min_frontier_cells, 1)
        check_range("agent.min_frontier_distance", min_frontier_distance, 0)
        self.min_frontier_cells = min_frontier_cells
        # the camera (1.31 m, tilted 30 deg down) never sees the floor within ~0.9 m of the
        # robot: frontiers there are seen only after leaving, so they are not goals
        self.min_frontier_distance = min_frontier_distance

    def select_goal(self, maps, pose, pmap, from_robot):
        front, fgrid = maps.frontiers_2d()
        fy, fx = np.nonzero(front)
        if len(fy) == 0:
            return None
        # pool frontier cells onto the planning grid, cluster them (8-connected)
        wx, wy = fgrid.cell_to_world(fy, fx)
        py, px = pmap.grid.world_to_cell(wx, wy)
        ok = pmap.grid.contains(py, px) & (
            np.hypot(wx - pose.x, wy - pose.y) >= self.min_frontier_distance
        ) & ~self._near_bad_goal(wx, wy)
        mask = np.zeros(pmap.grid.shape, dtype=bool)
        mask[py[ok], px[ok]] = True
        labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
        if n == 0:
            return None
        sizes = ndimage.sum_labels(mask, labels, index=np.arange(1, n + 1))
        # frontier cells sit next to unknown space: reach them through their free neighbourhood
        reach = ndimage.grey_erosion(np.where(np.isfinite(from_robot), from_robot, np.inf),
                                     size=(5, 5))
        cost = np.where(mask, reach, np.inf)
        best_cost = ndimage.minimum(cost, labels, index=np.arange(1, n + 1))
        best_cost = np.where(sizes >= self.min_frontier_cells, best_cost, np.inf)
        best_cost = np.where(best_cost < self.goal_reached, np.inf, best_cost)
        if not np.isfinite(best_cost).any():
            return None
        lab = int(np.argmin(best_cost)) + 1
        cells = np.argwhere((labels == lab) & np.isfinite(cost))
        c = cells[np.argmin(cost[cells[:, 0], cells[:, 1]])]
        gx, gy = pmap.grid.cell_to_world(c[0], c[1])
        return float(gx), float(gy)
