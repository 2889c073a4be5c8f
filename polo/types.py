"""Shared dataclasses and Protocols: the contract between simulator, perception, mapping, agents,
metrics and runners.

Conventions used everywhere in the project:

* World frame: x east, y north, z up, metres. Yaw is radians counter-clockwise from +x.
* Every grid is indexed ``[z, y, x]`` (3D) or ``[y, x]`` (2D); cell ``(iy, ix)`` covers
  ``[origin_x + ix * res, origin_x + (ix + 1) * res)`` and likewise in y. See :class:`GridSpec2D`.
* Camera frame is OpenCV: x right, y down, z forward. Depth is *planar* (distance along the optical
  axis), float32 metres; pixels with no surface within ``max_depth`` hold ``np.inf``.
* Instance ids are ints >= 0; ``-1`` means no geometry hit.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


class Action(enum.IntEnum):
    """Discrete actions of the Stretch-like robot."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3


class Kind(str, enum.Enum):
    """What role a geom plays in the house."""

    FLOOR = "floor"
    WALL = "wall"
    RECEPTACLE = "receptacle"
    OBJECT = "object"
    CLUTTER = "clutter"


@dataclass(frozen=True)
class Pose:
    """Robot base pose on the floor plane."""

    x: float
    y: float
    yaw: float

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw], dtype=np.float64)


@dataclass(frozen=True)
class CameraSpec:
    """Pinhole depth camera mounted on the robot.

    ``width`` x ``height`` is the simulated image; ``ref_width`` x ``ref_height`` is the real camera
    (OVMM's portrait 480x640) whose resolution the detector model uses to judge angular size.
    The values are owned by ``sim.camera`` in ``conf/sim/mujoco_house.yaml``
    (``polo.testing.camera(**replaced)`` builds that camera outside a run).
    """

    width: int
    height: int
    hfov_deg: float
    mount_height: float
    tilt_deg: float
    max_depth: float
    ref_width: int
    ref_height: int

    def __post_init__(self) -> None:
        from polo.errors import check_range

        check_range("sim.camera.width", self.width, 1)
        check_range("sim.camera.height", self.height, 1)
        check_range("sim.camera.hfov_deg", self.hfov_deg, 0, 180, lo_open=True, hi_open=True)
        check_range("sim.camera.mount_height", self.mount_height, 0, lo_open=True)
        check_range("sim.camera.tilt_deg", self.tilt_deg, -90, 90)
        check_range("sim.camera.max_depth", self.max_depth, 0, lo_open=True)
        check_range("sim.camera.ref_width", self.ref_width, 1)
        check_range("sim.camera.ref_height", self.ref_height, 1)

    @property
    def fx(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy(self) -> float:
        return self.fx  # square pixels

    @property
    def cx(self) -> float:
        return self.width / 2.0

    @property
    def cy(self) -> float:
        return self.height / 2.0

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan((self.height / 2.0) / self.fy))

    @property
    def ref_scale(self) -> float:
        """Linear factor from simulated pixels to real-camera pixels."""
        return self.ref_width / self.width


@dataclass(frozen=True)
class GridSpec2D:
    """A regular 2D grid on the floor plane; arrays on it are indexed ``[iy, ix]``."""

    origin_x: float
    origin_y: float
    resolution: float
    ny: int
    nx: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    def world_to_cell(self, x, y):
        """World coords -> integer (iy, ix); may be out of bounds (check with ``contains``)."""
        ix = np.floor((np.asarray(x) - self.origin_x) / self.resolution).astype(np.int64)
        iy = np.floor((np.asarray(y) - self.origin_y) / self.resolution).astype(np.int64)
        return iy, ix

    def cell_to_world(self, iy, ix):
        """Cell centres in world coordinates (x, y)."""
        x = self.origin_x + (np.asarray(ix) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(iy) + 0.5) * self.resolution
        return x, y

    def contains(self, iy, ix):
        iy, ix = np.asarray(iy), np.asarray(ix)
        return (iy >= 0) & (iy < self.ny) & (ix >= 0) & (ix < self.nx)


@dataclass(frozen=True)
class Surface:
    """A horizontal, axis-aligned receptacle surface objects can rest on."""

    instance_id: int
    xmin: float
    ymin: float
    xmax: float
    ymax: float
    z: float

    @property
    def area(self) -> float:
        return (self.xmax - self.xmin) * (self.ymax - self.ymin)


@dataclass(frozen=True)
class Instance:
    """One object instance of the house (one or more MuJoCo geoms share it)."""

    instance_id: int
    category: str
    kind: Kind
    room: int  # index into House.rooms, -1 if none (walls)
    aabb_min: tuple[float, float, float]
    aabb_max: tuple[float, float, float]
    support_id: int = -1  # receptacle instance an object rests on
    surfaces: tuple[Surface, ...] = ()  # receptacle surfaces (shelf levels, table top, ...)


@dataclass(frozen=True)
class Room:
    room_id: int
    room_type: str
    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def area(self) -> float:
        return (self.xmax - self.xmin) * (self.ymax - self.ymin)


@dataclass(frozen=True)
class Door:
    """A doorway gap in a wall; ``axis`` is the wall direction ('x' or 'y')."""

    x: float
    y: float
    width: float
    axis: str
    rooms: tuple[int, int]


@dataclass
class House:
    """A generated house: layout, instances and the MJCF that realises it."""

    seed: int
    rooms: list[Room]
    doors: list[Door]
    instances: dict[int, Instance]
    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax of the footprint
    mjcf: str
    # obstacle footprints for robot collision, (N, 4) xmin, ymin, xmax, ymax (things between
    # 0.1 m and robot height)
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    @property
    def floor_area(self) -> float:
        return float(sum(r.area for r in self.rooms))

    def instance_categories(self) -> dict[int, str]:
        return {i: inst.category for i, inst in self.instances.items()}


@dataclass(frozen=True)
class EpisodeSpec:
    """One evaluation episode: "find ``goal_category`` on ``receptacle_category``"."""

    episode_id: str
    split: str
    house_seed: int
    goal_category: str
    receptacle_category: str
    start: Pose
    goal_instance_ids: tuple[int, ...]
    shortest_path: float  # geodesic start -> success region, metres (the l of SPL)


@dataclass(frozen=True)
class Task:
    """What an agent is told about its episode (no ground truth)."""

    goal_category: str
    receptacle_category: str


@dataclass
class EpisodeTruth:
    """Ground truth for metrics and labels only, never for agents (the oracle is the exception)."""

    grid: GridSpec2D
    navigable: np.ndarray  # bool [ny, nx]: robot centre may stand here
    floor: np.ndarray  # bool [ny, nx]: inside the house
    success_region: np.ndarray  # bool [ny, nx]
    geodesic: np.ndarray  # float [ny, nx]: geodesic distance to success region (inf unreachable)
    goal_instance_ids: tuple[int, ...]
    goal_positions: np.ndarray  # (G, 3) centres of goal instances
    promising_surfaces: tuple[Surface, ...]  # top surfaces of the episode's receptacle category
    # where a STOP succeeds when it differs from success_region (sim.success_cells=any: every
    # cell within the distance that sees a goal, its centre navigable or not); None = the region
    stop_region: np.ndarray | None = None

    @property
    def stop_cells(self) -> np.ndarray:
        """bool [ny, nx]: the cells where a STOP succeeds (``stop_region`` where the simulator
        made one, else ``success_region``)."""
        return self.success_region if self.stop_region is None else self.stop_region


@dataclass
class Observation:
    """What the robot senses after a reset or step."""

    depth: np.ndarray  # float32 [H, W], planar metres, inf = no return within max_depth
    instance_ids: np.ndarray  # int32 [H, W], -1 = no hit
    pose: Pose
    step: int = 0
    collided: bool = False
    rgb: np.ndarray | None = None  # uint8 [H, W, 3] when rendering RGB


@dataclass
class Detection:
    """Per-pixel detector scores in [0, 1] for the goal and the receptacle category."""

    s_goal: np.ndarray  # float32 [H, W]
    s_recp: np.ndarray  # float32 [H, W]


@dataclass
class ScoringGrid:
    """The 10 cm grid POLo scores on, indexed ``[z, y, x]``.

    ``state`` is UNKNOWN / FREE / OCCUPIED; ``prob`` is p(v) (0 on free, p0 on unknown).
    Layer k spans heights ``[k * res, (k + 1) * res)``.
    """

    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2

    state: np.ndarray  # int8 [Z, Y, X]
    prob: np.ndarray  # float32 [Z, Y, X]
    grid: GridSpec2D  # horizontal placement, resolution = voxel size


@dataclass
class Percept:
    """Everything an agent may use at one step."""

    obs: Observation
    detection: Detection
    maps: MapView | None = None


@runtime_checkable
class MapView(Protocol):
    """Read access to an agent's maps (implemented by the mapper)."""

    def explored_2d(self) -> tuple[np.ndarray, GridSpec2D]: ...
    def navigable_2d(self) -> tuple[np.ndarray, GridSpec2D]: ...
    def frontiers_2d(self) -> tuple[np.ndarray, GridSpec2D]: ...
    def scoring_grid(self, center_x: float, center_y: float, size: int) -> ScoringGrid: ...
    def max_goal_probability(self) -> tuple[float, np.ndarray]: ...
    def goal_probability_at(self, xyz) -> float: ...


@runtime_checkable
class Scorer(Protocol):
    """What a map agent asks of a scorer (exact POLo, POLo-R, POLo-2D, the baselines, POLoNet).

    ``select_candidates`` picks the cells to score among the True cells of ``mask`` (all of them,
    or a random subset for POLo-R style scorers, drawn with ``rng``); ``sums`` returns the
    exploration and exploitation sums of each candidate (zeros where a scorer has one sum). The
    agent combines them as (explore + beta exploit) exp(-lambda d)
    (:func:`polo.scoring.combine_sums`); ``uses_beta`` says whether the second sum can be non-zero,
    i.e. whether beta changes this scorer's decisions (recorded with every result)."""

    uses_beta: bool

    def select_candidates(self, mask: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...
    def sums(self, grid: ScoringGrid, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class Simulator(Protocol):
    camera: CameraSpec

    def reset(self, episode: EpisodeSpec) -> Observation: ...
    def step(self, action: Action) -> Observation: ...
    def episodes(self, split: str, count: int | None = None) -> list[EpisodeSpec]: ...

    @property
    def house(self) -> House: ...

    @property
    def truth(self) -> EpisodeTruth: ...


@runtime_checkable
class Detector(Protocol):
    def reset(
        self,
        *,
        goal_category: str,
        receptacle_category: str,
        instance_categories: dict[int, str],
        camera: CameraSpec,
        seed: int,
    ) -> None: ...

    def __call__(self, obs: Observation) -> Detection: ...


@runtime_checkable
class Mapper(MapView, Protocol):
    def reset(self, pose: Pose, camera: CameraSpec, task: Task) -> None: ...
    def update(self, obs: Observation, detection: Detection) -> None: ...


@runtime_checkable
class Agent(Protocol):
    """An agent: what :func:`polo.episode.run_episode` asks of it. ``uses_maps``: the loop
    updates the mapper and passes it as ``percept.maps``. ``uses_beta``: whether ``agent.beta``
    changes its decisions (recorded with every result; the results table shows no beta for the
    others). ``needs_truth``: the loop hands it the episode's ground truth by ``set_truth``
    after ``reset`` (the oracle, and only the oracle). ``seed`` is called before every
    ``reset`` with the episode's seed (:func:`polo.episode.episode_seed`). ``last_info``
    describes the latest decision (goal, path, score map) for hooks and recordings.
    :class:`BaseAgent` gives the defaults (no maps, no beta, no truth, no randomness)."""

    name: str
    uses_maps: bool
    uses_beta: bool
    needs_truth: bool
    last_info: AgentInfo | None

    def seed(self, seed: int) -> None: ...
    def reset(self, task: Task, camera: CameraSpec) -> None: ...
    def set_truth(self, truth: EpisodeTruth) -> None: ...
    def act(self, percept: Percept) -> Action: ...


class BaseAgent:
    """Defaults for :class:`Agent`'s optional parts: no maps, no beta, no ground truth, nothing
    random to seed. An agent subclasses it and writes ``reset`` and ``act``."""

    name: str = ""
    uses_maps: bool = False
    uses_beta: bool = False
    needs_truth: bool = False
    last_info: AgentInfo | None = None

    def seed(self, seed: int) -> None:
        """Nothing random: the episode's seed is not needed."""

    def set_truth(self, truth: EpisodeTruth) -> None:
        raise TypeError(f"agent {self.name or type(self).__name__} does not take ground truth "
                        "(needs_truth is False)")


@dataclass
class AgentInfo:
    """What an agent exposes about its decision at a step (for recordings; optional fields)."""

    mode: str = ""  # e.g. "explore", "approach", "stop"
    goal_xy: tuple[float, float] | None = None
    path_xy: np.ndarray | None = None  # (K, 2) planned waypoints, world metres
    score_map: np.ndarray | None = None  # [Y, X] current score heat map (e.g. POLo scores)
    score_grid: GridSpec2D | None = None  # placement of score_map
    # set only on the step a new exploration goal was chosen: how (``full`` / ``lazy`` scoring,
    # ``fallback``, ``frontier``), its goal, path cost (m) and, for scorers, its sums and score
    selection: dict | None = None


@runtime_checkable
class Recorder(Protocol):
    """Per-episode trajectory recording (only the recorder module touches rerun)."""

    errors: dict[str, int]  # logging failures of the current episode, by item (empty: none)

    def start_episode(self, episode: EpisodeSpec, house: House, truth: EpisodeTruth) -> None: ...
    def log_step(
        self,
        step: int,
        percept: Percept,
        action: Action,
        info: AgentInfo | None,
        metrics: dict[str, float],
    ) -> None: ...
    def end_episode(self, result: dict) -> str | None: ...


@dataclass
class EpisodeContext:
    """What the hooks of one :func:`polo.episode.run_episode` share: the episode and its
    components (``mapper`` is None when the agent keeps no maps), the latest observation
    (``obs``, kept current by the loop) and ``metrics``, the running figures of the step (the
    loop's ``path_length``; the coverage hook's areas) that later hooks, such as the recorder,
    read."""

    episode: EpisodeSpec
    house: House
    truth: EpisodeTruth
    camera: CameraSpec
    agent: Agent
    mapper: Mapper | None
    obs: Observation
    metrics: dict[str, float] = field(default_factory=dict)


@runtime_checkable
class EpisodeHook(Protocol):
    """Observes one episode of :func:`polo.episode.run_episode` (coverage, stall metrics,
    traces, recorders); it never changes what happens. ``start`` receives the episode's
    :class:`EpisodeContext`; ``step`` every decision (before the action is executed); ``end``
    the record so far, and returns fields to add to it."""

    def start(self, ctx: EpisodeContext) -> None: ...
    def step(self, step: int, percept: Percept, action: Action, info: AgentInfo | None) -> None: ...
    def end(self, result: dict) -> dict: ...


@runtime_checkable
class Logger(Protocol):
    """Experiment logger (wandb offline, or none)."""

    def start(
        self, *, name: str, config: dict, output_dir: str, group: str | None = None
    ) -> None: ...
    def log(self, metrics: dict[str, float], step: int | None = None) -> None: ...
    def log_table(self, key: str, rows: list[dict]) -> None: ...
    def finish(self, exit_code: int = 0) -> None: ...
