"""The simulator: ``MujocoHouseSim``, the :class:`polo.types.Simulator` of ``sim=mujoco_house``.

* Motion is kinematic on the floor plane: the robot is a disc of ``robot_radius`` that collides
  with ``House.obstacles`` (footprints of walls, furniture and clutter). MOVE_FORWARD sweeps the
  disc along its heading and stops at first contact (``collided=True``); turns are exact. The
  same rule gives navigability (:mod:`polo.sim.world`, :mod:`polo.sim.truth`).
* Sensing: depth and instance ids from :mod:`polo.sim.cameras` (``backend`` egl or raycast),
  RGB with ``render_rgb``; depth beyond ``camera.max_depth`` is inf with id -1.
* Houses come from a :class:`~polo.sim.store.HouseStore` (generated with
  :class:`~polo.sim.house.HouseParams`), episodes and their ground truth from an
  :class:`~polo.sim.episodes.EpisodeDataset`; the simulator keeps thin methods that delegate to
  them (``episodes``, ``house_episodes``, ``start_cells``, ...).

The constructor has no defaults: ``conf/sim/mujoco_house.yaml`` is the one source of every value
(tests and benchmarks build the simulator from the composed config, ``polo.testing.make_sim``).
Each key is validated once, where its value lives: motion and sensing keys here, house-generation
keys in ``HouseParams``, ``nav_resolution`` / ``house_cache_size`` in ``HouseStore``, episode keys
in ``EpisodeDataset``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from polo.errors import ConfigError, PoloError, check_choice, check_range
from polo.geometry import camera_rotation
from polo.sim.cameras import GLCamera, RayCamera, mujoco_cam_xmat
from polo.sim.episodes import EpisodeDataset
from polo.sim.house import HouseParams
from polo.sim.store import HouseState, HouseStore
from polo.sim.world import CompiledHouse, sweep_disc
from polo.types import Action, CameraSpec, EpisodeSpec, EpisodeTruth, House, Observation, Pose

BACKENDS = ("egl", "raycast")


class MujocoHouseSim:
    """The ``Simulator`` protocol of :mod:`polo.types` (see the module docstring for the rules)."""

    def __init__(
        self,
        *,
        seed: int,
        camera: CameraSpec | Mapping[str, Any],
        robot_radius: float,
        robot_height: float,
        forward_step: float,
        turn_deg: float,
        max_steps: int,
        backend: str,
        render_rgb: bool,
        raycast_threads: int,
        success_distance: float,
        success_cells: str,
        min_start_distance: float,
        start_clearance: float,
        min_start_area: float,
        nav_resolution: float,
        goal_categories: list[str] | None,
        num_test_houses: int,
        num_test_episodes: int,
        episodes_per_house: int,
        house_cache_size: int,
        min_rooms: int,
        max_rooms: int,
        room_area: tuple[float, float] | list[float],
        max_size: float,
        min_room_dim: float,
        door_width: tuple[float, float] | list[float],
        extra_door_prob: float,
        clutter: bool,
        max_objects_per_receptacle: int,
        min_receptacles: int,
    ):
        if not isinstance(camera, CameraSpec):
            try:
                camera = CameraSpec(**dict(camera))
            except TypeError as exc:
                raise ConfigError("sim.camera", str(exc)) from None
        check_range("sim.seed", seed, 0)
        if int(seed) != seed:
            raise ConfigError("sim.seed", f"expected an integer, got {seed!r}")
        check_range("sim.robot_radius", robot_radius, 0.0, 1.0, lo_open=True)
        check_range("sim.forward_step", forward_step, 0.0, 2.0, lo_open=True)
        check_range("sim.turn_deg", turn_deg, 0.0, 180.0, lo_open=True)
        check_range("sim.max_steps", max_steps, 1)
        check_choice("sim.backend", backend, BACKENDS)
        check_range("sim.raycast_threads", raycast_threads, 1, 64)
        self.seed = int(seed)
        self.camera = camera
        self.robot_radius = float(robot_radius)
        self.forward_step = float(forward_step)
        self.turn_deg = float(turn_deg)
        self.turn = math.radians(float(turn_deg))  # radians
        self.max_steps = int(max_steps)
        self.backend = backend
        self.render_rgb = bool(render_rgb)
        self.raycast_threads = int(raycast_threads)
        self.house_params = HouseParams(
            min_rooms=min_rooms,
            max_rooms=max_rooms,
            room_area=room_area,
            max_size=max_size,
            min_room_dim=min_room_dim,
            door_width=door_width,
            extra_door_prob=extra_door_prob,
            clutter=clutter,
            max_objects_per_receptacle=max_objects_per_receptacle,
            min_receptacles=min_receptacles,
            robot_height=robot_height,
        )
        self.houses = HouseStore(
            self.house_params,
            robot_radius=self.robot_radius,
            nav_resolution=nav_resolution,
            cache_size=house_cache_size,
        )
        self.dataset = EpisodeDataset(
            self.houses,
            camera=camera,
            success_distance=success_distance,
            success_cells=success_cells,
            min_start_distance=min_start_distance,
            start_clearance=start_clearance,
            min_start_area=min_start_area,
            goal_categories=goal_categories,
            num_test_houses=num_test_houses,
            num_test_episodes=num_test_episodes,
            episodes_per_house=episodes_per_house,
        )
        self._state: HouseState | None = None
        self._episode: EpisodeSpec | None = None
        self._truth: EpisodeTruth | None = None
        self._pose = Pose(0.0, 0.0, 0.0)
        self._step = 0
        self._stopped = False
        self._path_length = 0.0
        self._gl: GLCamera | None = None
        self._gl_context = None
        self._ray: RayCamera | None = None
        self._pool: ThreadPoolExecutor | None = None

    # -- houses and episodes (delegated) -------------------------------------------------------

    def load_house(self, house_seed: int) -> HouseState:
        """Generate + compile (cached) the house ``house_seed`` with its navigability grid."""
        return self.houses.load(house_seed)

    def register_house(self, house: House) -> None:
        """Use a hand-made (or edited) house for ``house.seed`` instead of a generated one."""
        self.houses.register(house)

    def house_for_seed(self, house_seed: int) -> House:
        return self.houses.load(house_seed).compiled.house

    def floor_area(self, house_seed: int) -> float:
        """The floor area (m^2) of house ``house_seed``, as records' ``floor_area`` gives it."""
        st = self.houses.load(house_seed)
        return round(float(st.floor.sum()) * st.grid.resolution ** 2, 3)

    def episodes(self, split: str, count: int | None = None) -> list[EpisodeSpec]:
        """Deterministic episodes of a split (:meth:`EpisodeDataset.episodes`)."""
        return self.dataset.episodes(split, count)

    def house_episodes(
        self, house_seed: int, count: int = 1, split: str = "custom"
    ) -> list[EpisodeSpec]:
        """``count`` episodes in one given house; PoloError if the house has none."""
        return self.dataset.house_episodes(house_seed, count, split)

    def goal_pairs(self, house: House) -> list[tuple[str, str]]:
        """(goal category, receptacle category) pairs present in a house, sorted."""
        return self.dataset.goal_pairs(house)

    def near_goal_episode(
        self, episode: EpisodeSpec, min_distance: float, max_distance: float
    ) -> EpisodeSpec | None:
        """``episode`` restarted near its goal (:meth:`EpisodeDataset.near_goal_episode`)."""
        return self.dataset.near_goal_episode(episode, min_distance, max_distance)

    def start_cells(self, house_seed: int) -> np.ndarray:
        """Cells an episode may start from (:meth:`EpisodeDataset.start_cells`)."""
        return self.dataset.start_cells(house_seed)

    def start_clearance_of(self, episode: EpisodeSpec) -> float:
        """Distance (m) from an episode's start to the nearest obstacle footprint."""
        return self.dataset.start_clearance_of(episode)

    # -- episode -------------------------------------------------------------------------------

    def reset(self, episode: EpisodeSpec) -> Observation:
        st = self.houses.load(episode.house_seed)
        truth = self.dataset.episode_truth(episode)
        if self._state is not st:
            self._close_cameras()
        self._state = st
        self.houses.pinned = st
        self._episode = episode
        self._truth = truth
        self._pose = Pose(
            float(episode.start.x), float(episode.start.y), _wrap(float(episode.start.yaw))
        )
        self._step = 0
        self._stopped = False
        self._path_length = 0.0
        return self._observe(collided=False)

    def step(self, action: Action) -> Observation:
        if self._state is None:
            raise PoloError("sim.step called before sim.reset")
        action = Action(action)
        self._step += 1
        collided = False
        p = self._pose
        if action == Action.MOVE_FORWARD:
            dx = self.forward_step * math.cos(p.yaw)
            dy = self.forward_step * math.sin(p.yaw)
            t, collided = sweep_disc(
                p.x, p.y, dx, dy, self._state.compiled.house.obstacles, self.robot_radius
            )
            self._pose = Pose(p.x + t * dx, p.y + t * dy, p.yaw)
            self._path_length += t * self.forward_step
        elif action == Action.TURN_LEFT:
            self._pose = Pose(p.x, p.y, _wrap(p.yaw + self.turn))
        elif action == Action.TURN_RIGHT:
            self._pose = Pose(p.x, p.y, _wrap(p.yaw - self.turn))
        else:
            self._stopped = True
        return self._observe(collided=collided)

    # -- sensing -------------------------------------------------------------------------------

    def render(
        self, pose: Pose, backend: str | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Depth, instance ids (and RGB when ``render_rgb``) at ``pose`` in the current house."""
        if self._state is None:
            raise PoloError("sim.render called before sim.reset")
        backend = backend or self.backend
        cam = self.camera
        rot = camera_rotation(pose.yaw, cam.tilt_deg)
        origin = np.array([pose.x, pose.y, cam.mount_height])
        if backend == "egl":
            depth, ids = self._gl_camera().depth_ids(
                origin, mujoco_cam_xmat(pose.yaw, cam.tilt_deg)
            )
        else:
            depth, ids = self._ray_camera().depth_ids(origin, rot)
        far = ~(depth <= cam.max_depth)
        depth[far] = np.inf
        ids[far] = -1
        rgb = None
        if self.render_rgb:
            rgb = self._gl_camera().rgb(origin, mujoco_cam_xmat(pose.yaw, cam.tilt_deg))
        return depth, ids, rgb

    def _observe(self, collided: bool) -> Observation:
        depth, ids, rgb = self.render(self._pose)
        return Observation(
            depth=depth,
            instance_ids=ids,
            pose=self._pose,
            step=self._step,
            collided=collided,
            rgb=rgb,
        )

    def _gl_camera(self) -> GLCamera:
        if self._gl is None:
            self._gl = GLCamera(self._state.compiled, self.camera, self._gl_context)
            self._gl_context = self._gl.gl
        return self._gl

    def _ray_camera(self) -> RayCamera:
        if self._ray is None:
            if self.raycast_threads > 1 and self._pool is None:
                self._pool = ThreadPoolExecutor(self.raycast_threads)
            self._ray = RayCamera(
                self._state.compiled, self.camera, self.raycast_threads, self._pool
            )
        return self._ray

    def _close_cameras(self) -> None:
        if self._gl is not None:
            self._gl.close()
            self._gl = None
        self._ray = None

    def close(self) -> None:
        self._close_cameras()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._gl_context is not None:
            self._gl_context.free()
            self._gl_context = None

    # -- properties ----------------------------------------------------------------------------

    @property
    def pose(self) -> Pose:
        return self._pose

    @property
    def house(self) -> House:
        if self._state is None:
            raise PoloError("sim.house is undefined before sim.reset")
        return self._state.compiled.house

    @property
    def compiled(self) -> CompiledHouse:
        if self._state is None:
            raise PoloError("sim.compiled is undefined before sim.reset")
        return self._state.compiled

    @property
    def truth(self) -> EpisodeTruth:
        if self._truth is None:
            raise PoloError("sim.truth is undefined before sim.reset")
        return self._truth

    @property
    def episode(self) -> EpisodeSpec | None:
        return self._episode

    @property
    def steps(self) -> int:
        return self._step

    @property
    def path_length(self) -> float:
        return self._path_length

    @property
    def done(self) -> bool:
        """STOP was called or the step budget is spent."""
        return self._stopped or self._step >= self.max_steps

    def in_success_region(self, pose: Pose | None = None) -> bool:
        """Whether a STOP at ``pose`` (default: the current pose) would succeed."""
        p = pose or self._pose
        t = self.truth
        iy, ix = t.grid.world_to_cell(p.x, p.y)
        return bool(t.grid.contains(iy, ix) and t.stop_cells[int(iy), int(ix)])

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
