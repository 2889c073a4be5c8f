"""The behaviour every map agent shares (:class:`MapAgent`); subclasses pick the goals.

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

from polo.agents.approach import GoalApproach
from polo.agents.following import FieldFollowing
from polo.agents.watchdog import ProgressWatch, Watchdog
from polo.errors import check_choice, check_range
from polo.planning.follower import BumpMemory
from polo.planning.planner import GeodesicPlanner, PlanningMap
from polo.types import (
    Action,
    AgentInfo,
    BaseAgent,
    CameraSpec,
    MapView,
    Percept,
    Pose,
    Task,
)


class MapAgent(GoalApproach, Watchdog, FieldFollowing, BaseAgent):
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
        confirm_stop: when set (frames), within reach of a found goal STOP only on a frame whose
            detector scores a goal pixel at or above :data:`CONFIRM_SCORE` within
            :data:`CONFIRM_RADIUS` of it; meanwhile turn to face it, and after this many
            frames without one set it aside for :data:`CONFIRM_HOLD` steps and search on
            (None: STOP at once). A single false detection raises a voxel past ``p_stop``;
            the goal itself is detected in about 40% of the noisy detector's close views.
        approach_sources: the cells the approach to a found goal plans to: ``any`` cell of the
            ring, or ``explored``: only the ring's cells the map has explored, unless it has
            none (a goal on a counter against a wall has ring cells behind the wall, unknown,
            so a path there through the unknown goes round the outside of the house).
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
        approach_sources: str,
        confirm_stop: int | None,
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
        if confirm_stop is not None:
            check_range("agent.confirm_stop", confirm_stop, 1, 100)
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
        self.confirm_stop = None if confirm_stop is None else int(confirm_stop)
        check_choice("agent.look_around", look_around, ("none", "start", "goals"))
        check_choice("agent.approach_sources", approach_sources, ("any", "explored"))
        self.approach_sources = approach_sources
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
        self._progress = ProgressWatch(self.progress_distance, self.progress_steps)
        self._blocked_passages = 0
        # approach_guard's watchdog: progress toward the found target, which target, its blocks
        self._approach = ProgressWatch(self.progress_distance, self.progress_steps)
        self._approach_key: tuple | None = None
        self._approach_blocks = 0
        self._stand: tuple | None = None  # stop_in_view: (stand x, y, target x, y, since step)
        self._wide: tuple | None = None  # approach_reach: the target approached on the wide ring
        self._det: np.ndarray | None = None  # detection_target: the detected goal point (x, y, z)
        self._unconfirmed: list[tuple[np.ndarray, int]] = []  # confirm_stop: (target, step)
        self._confirm_n = 0  # confirm_stop: frames within reach of the target without a detection
        self._selection: dict | None = None  # how the last goal was chosen (AgentInfo.selection)
        self._look = self._full_turn if self.look_around != "none" else 0  # turns left to make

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
        action = self._approach_step(percept, maps, pose)
        if action is not None:
            return action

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

    def select_goal(self, maps: MapView, pose: Pose, pmap: PlanningMap,
                    from_robot: np.ndarray) -> tuple[float, float] | None:
        raise NotImplementedError
