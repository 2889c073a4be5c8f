"""``sim=mujoco_house``: procedural houses in MuJoCo, sensed by a depth + instance-id camera.

* Motion is kinematic on the floor plane: the robot is a disc of ``robot_radius`` that collides
  with ``House.obstacles`` (footprints of walls, furniture and clutter). MOVE_FORWARD sweeps the
  disc along its heading and stops at first contact (``collided=True``); turns are exact.
* Navigability (``EpisodeTruth.navigable``) uses the very same rule: a cell centre is navigable iff
  the disc there overlaps no obstacle footprint (and lies on the house floor).
* Geodesic distances are an 8-connected Dijkstra on the navigability grid (step cost ``res``,
  diagonal ``sqrt(2) * res``, no corner cutting); it over-estimates Euclidean path length by at
  most ~8% in open space.
* Success region: navigable cells whose centre lies within ``success_distance`` (horizontal) of a
  goal object's centre and whose camera point (cell centre at ``camera.mount_height``) sees the
  object's centre (``mj_multiRay`` against the model, the object's own body excluded).
* Camera: ``backend="egl"`` renders depth and segmentation in one OpenGL pass (MuJoCo renderer
  internals, software GL through ``MUJOCO_GL=egl``); ``backend="raycast"`` casts one ray per pixel
  with ``mj_multiRay`` (no GL). Both follow ``polo.geometry`` (OpenCV frame, planar depth, pixel
  centres at +0.5, row 0 at the top).
"""

from __future__ import annotations

import heapq
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")
# MuJoCo refuses to import at all with an unknown MUJOCO_GL, which would also break the GL-free
# raycast backend: import it with GL disabled and report the bad value when a GL camera is asked
# for (sim.backend=egl).
VALID_MUJOCO_GL = ("egl", "osmesa", "glx", "glfw", "enable", "enabled", "on", "true", "1", "",
                   "disable", "disabled", "off", "false", "0")
BAD_MUJOCO_GL = (os.environ["MUJOCO_GL"]
                 if os.environ["MUJOCO_GL"].lower().strip() not in VALID_MUJOCO_GL else None)
if BAD_MUJOCO_GL is not None:
    os.environ["MUJOCO_GL"] = "disable"

from collections import OrderedDict  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402

import mujoco  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

from polo.errors import ConfigError, PoloError, check_choice, check_range  # noqa: E402
from polo.geometry import camera_rotation, pixel_rays_camera  # noqa: E402
from polo.sim.catalogue import OBJECT_CATEGORIES  # noqa: E402
from polo.sim.house import HouseParams, generate_house  # noqa: E402
from polo.types import (  # noqa: E402
    Action,
    CameraSpec,
    EpisodeSpec,
    EpisodeTruth,
    GridSpec2D,
    House,
    Kind,
    Observation,
    Pose,
)

SPLIT_SEED_BASE = {"test": 10_000, "val": 20_000, "train": 100_000}
DEFAULT_SPLIT_COUNT = {"val": 100, "train": 1000}
BACKENDS = ("egl", "raycast")
GRID_MARGIN = 0.25  # metres of grid around the house footprint


# ---------------------------------------------------------------------------------------------
# Compiled model


@dataclass
class CompiledHouse:
    """A house compiled to MuJoCo with the geom -> instance lookup."""

    house: House
    model: mujoco.MjModel
    data: mujoco.MjData
    geom_instance: np.ndarray  # int32 [ngeom]: instance id per geom id
    instance_body: dict[int, int]  # small object instance -> its body id


def compile_house(house: House) -> CompiledHouse:
    """Compile ``house.mjcf`` and build the geom-id -> instance-id table from geom names."""
    model = mujoco.MjModel.from_xml_string(house.mjcf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lut = np.full(model.ngeom, -1, dtype=np.int32)
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if name.startswith("i"):
            lut[g] = int(name[1:].split("_", 1)[0])
    bodies = {}
    for b in range(model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
        if name.startswith("b"):
            bodies[int(name[1:])] = b
    return CompiledHouse(house, model, data, lut, bodies)


# ---------------------------------------------------------------------------------------------
# Navigation geometry (shared by motion and ground truth)


def disc_clearance_sq(xy: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Squared distance from each point (K, 2) to each AABB footprint (N, 4): (K, N)."""
    x, y = xy[:, 0:1], xy[:, 1:2]
    dx = np.maximum(np.maximum(obstacles[None, :, 0] - x, 0.0), x - obstacles[None, :, 2])
    dy = np.maximum(np.maximum(obstacles[None, :, 1] - y, 0.0), y - obstacles[None, :, 3])
    return dx * dx + dy * dy


def disc_is_free(xy: np.ndarray, obstacles: np.ndarray, radius: float) -> np.ndarray:
    """The motion rule: a disc at each point (K, 2) is free iff it overlaps no footprint."""
    if len(obstacles) == 0:
        return np.ones(len(xy), dtype=bool)
    return np.all(disc_clearance_sq(xy, obstacles) >= radius * radius - 1e-12, axis=1)


def sweep_disc(
    x: float,
    y: float,
    dx: float,
    dy: float,
    obstacles: np.ndarray,
    radius: float,
    substep: float = 0.01,
) -> tuple[float, bool]:
    """Largest fraction t in [0, 1] the disc can move along (dx, dy) from (x, y), and whether
    it was stopped. Sub-steps of ``substep`` m, then bisection to ~0.1 mm at first contact."""
    length = math.hypot(dx, dy)
    if length == 0.0:
        return 0.0, False
    pad = radius + 1e-6
    lo_x, hi_x = min(x, x + dx) - pad, max(x, x + dx) + pad
    lo_y, hi_y = min(y, y + dy) - pad, max(y, y + dy) + pad
    near = obstacles[
        (obstacles[:, 0] < hi_x)
        & (obstacles[:, 2] > lo_x)
        & (obstacles[:, 1] < hi_y)
        & (obstacles[:, 3] > lo_y)
    ]
    if len(near) == 0:
        return 1.0, False
    n = max(2, int(math.ceil(length / substep)) + 1)
    ts = np.linspace(0.0, 1.0, n)
    pts = np.stack([x + ts * dx, y + ts * dy], axis=1)
    free = disc_is_free(pts, near, radius)
    if free.all():
        return 1.0, False
    k = int(np.argmin(free))
    if k == 0:
        return 0.0, True  # already touching and pushing in
    a, b = ts[k - 1], ts[k]
    for _ in range(14):
        m = 0.5 * (a + b)
        if disc_is_free(np.array([[x + m * dx, y + m * dy]]), near, radius)[0]:
            a = m
        else:
            b = m
    return float(a), True


def house_grid(house: House, resolution: float) -> GridSpec2D:
    xmin, ymin, xmax, ymax = house.bounds
    ox, oy = xmin - GRID_MARGIN, ymin - GRID_MARGIN
    nx = int(math.ceil((xmax - xmin + 2 * GRID_MARGIN) / resolution - 1e-9))
    ny = int(math.ceil((ymax - ymin + 2 * GRID_MARGIN) / resolution - 1e-9))
    return GridSpec2D(ox, oy, resolution, ny, nx)


def floor_mask(house: House, grid: GridSpec2D) -> np.ndarray:
    """Cells whose centre is inside a room and not inside a wall."""
    xs, ys = grid.cell_to_world(np.arange(grid.ny)[:, None], np.arange(grid.nx)[None, :])
    xs, ys = np.broadcast_to(xs, grid.shape), np.broadcast_to(ys, grid.shape)
    mask = np.zeros(grid.shape, dtype=bool)
    for r in house.rooms:
        mask |= (xs >= r.xmin) & (xs < r.xmax) & (ys >= r.ymin) & (ys < r.ymax)
    for inst in house.instances.values():
        if inst.kind == Kind.WALL:
            mask &= ~(
                (xs >= inst.aabb_min[0])
                & (xs <= inst.aabb_max[0])
                & (ys >= inst.aabb_min[1])
                & (ys <= inst.aabb_max[1])
            )
    return mask


def navigability(
    obstacles: np.ndarray, grid: GridSpec2D, radius: float, floor: np.ndarray
) -> np.ndarray:
    """Cells where the robot disc overlaps no obstacle footprint (same rule as motion)."""
    nav = floor.copy()
    res = grid.resolution
    r2 = radius * radius - 1e-12
    for x0, y0, x1, y1 in obstacles:  # loop over obstacles; each touches a small window of cells
        ix0 = max(int(math.floor((x0 - radius - grid.origin_x) / res)), 0)
        ix1 = min(int(math.ceil((x1 + radius - grid.origin_x) / res)), grid.nx)
        iy0 = max(int(math.floor((y0 - radius - grid.origin_y) / res)), 0)
        iy1 = min(int(math.ceil((y1 + radius - grid.origin_y) / res)), grid.ny)
        if ix1 <= ix0 or iy1 <= iy0:
            continue
        cx = grid.origin_x + (np.arange(ix0, ix1) + 0.5) * res
        cy = grid.origin_y + (np.arange(iy0, iy1) + 0.5) * res
        dx = np.maximum(np.maximum(x0 - cx, 0.0), cx - x1)
        dy = np.maximum(np.maximum(y0 - cy, 0.0), cy - y1)
        blocked = dy[:, None] ** 2 + dx[None, :] ** 2 < r2
        nav[iy0:iy1, ix0:ix1] &= ~blocked
    return nav


@numba.njit(cache=True)
def _dijkstra(free: np.ndarray, src_y: np.ndarray, src_x: np.ndarray, res: float) -> np.ndarray:
    ny, nx = free.shape
    dist = np.full((ny, nx), np.inf)
    dys = np.array([-1, 1, 0, 0, -1, -1, 1, 1])
    dxs = np.array([0, 0, -1, 1, -1, 1, -1, 1])
    diag = res * math.sqrt(2.0)
    heap = [(0.0, np.int64(0), np.int64(0))]
    heap.pop()
    for k in range(len(src_y)):
        iy, ix = src_y[k], src_x[k]
        if free[iy, ix] and dist[iy, ix] > 0.0:
            dist[iy, ix] = 0.0
            heap.append((0.0, np.int64(iy), np.int64(ix)))
    heapq.heapify(heap)
    while len(heap) > 0:
        d, iy, ix = heapq.heappop(heap)
        if d > dist[iy, ix]:
            continue
        for k in range(8):
            jy, jx = iy + dys[k], ix + dxs[k]
            if jy < 0 or jy >= ny or jx < 0 or jx >= nx or not free[jy, jx]:
                continue
            if k >= 4:
                if not free[iy + dys[k], ix] or not free[iy, ix + dxs[k]]:
                    continue
                nd = d + diag
            else:
                nd = d + res
            if nd < dist[jy, jx]:
                dist[jy, jx] = nd
                heapq.heappush(heap, (nd, jy, jx))
    return dist


def geodesic_distance(navigable: np.ndarray, sources: np.ndarray, resolution: float) -> np.ndarray:
    """8-connected Dijkstra distance (m) from the ``sources`` mask over ``navigable`` cells."""
    sy, sx = np.nonzero(sources & navigable)
    return _dijkstra(navigable, sy.astype(np.int64), sx.astype(np.int64), float(resolution))


def line_of_sight(
    compiled: CompiledHouse, target: np.ndarray, points: np.ndarray, exclude_instance: int = -1
) -> np.ndarray:
    """Whether each point (K, 3) sees ``target`` (3,) unobstructed (rays cast from the target,
    the excluded instance's body ignored)."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    vec = np.ascontiguousarray(points - target[None, :], dtype=np.float64)
    n = len(vec)
    gid = np.empty(n, dtype=np.int32)
    dist = np.empty(n, dtype=np.float64)
    body = compiled.instance_body.get(exclude_instance, -1)
    cutoff = float(np.sqrt((vec**2).sum(axis=1)).max()) + 1.0
    mujoco.mj_multiRay(
        compiled.model,
        compiled.data,
        np.asarray(target, dtype=np.float64),
        vec.ravel(),
        None,
        1,
        body,
        gid,
        dist,
        None,
        n,
        cutoff,
    )
    # dist is in units of |vec|: a hit before 1 is an occluder between target and point
    return (gid < 0) | (dist >= 1.0 - 1e-9)


def make_episode_truth(
    compiled: CompiledHouse,
    grid: GridSpec2D,
    navigable: np.ndarray,
    floor: np.ndarray,
    goal_ids: tuple[int, ...],
    receptacle_category: str,
    camera: CameraSpec,
    success_distance: float,
) -> EpisodeTruth:
    """Ground truth of one episode (success region, geodesic field, promising surfaces)."""
    house = compiled.house
    res = grid.resolution
    success = np.zeros(grid.shape, dtype=bool)
    goal_pos = np.array(
        [
            (np.asarray(house.instances[g].aabb_min) + np.asarray(house.instances[g].aabb_max)) / 2
            for g in goal_ids
        ],
        dtype=np.float64,
    ).reshape(-1, 3)
    for g, c in zip(goal_ids, goal_pos, strict=True):
        iy0, ix0 = grid.world_to_cell(c[0] - success_distance, c[1] - success_distance)
        iy1, ix1 = grid.world_to_cell(c[0] + success_distance, c[1] + success_distance)
        iy0, ix0 = max(int(iy0), 0), max(int(ix0), 0)
        iy1, ix1 = min(int(iy1) + 1, grid.ny), min(int(ix1) + 1, grid.nx)
        yy, xx = np.mgrid[iy0:iy1, ix0:ix1]
        wx, wy = grid.cell_to_world(yy, xx)
        cand = navigable[iy0:iy1, ix0:ix1] & (
            (wx - c[0]) ** 2 + (wy - c[1]) ** 2 <= success_distance**2
        )
        if not cand.any():
            continue
        pts = np.stack([wx[cand], wy[cand], np.full(int(cand.sum()), camera.mount_height)], 1)
        vis = line_of_sight(compiled, c, pts, exclude_instance=g)
        sub = success[iy0:iy1, ix0:ix1]
        sub[cand] |= vis
    geo = geodesic_distance(navigable, success, res)
    surfaces = tuple(
        s
        for i in house.instances.values()
        if i.kind == Kind.RECEPTACLE and i.category == receptacle_category
        for s in i.surfaces
    )
    return EpisodeTruth(
        grid=grid,
        navigable=navigable,
        floor=floor,
        success_region=success,
        geodesic=geo,
        goal_instance_ids=tuple(goal_ids),
        goal_positions=goal_pos,
        promising_surfaces=surfaces,
    )


# ---------------------------------------------------------------------------------------------
# Cameras


def _mujoco_cam_xmat(yaw: float, tilt_deg: float) -> np.ndarray:
    """MuJoCo camera frame (x right, y up, looks along -z) from the OpenCV one."""
    return (camera_rotation(yaw, tilt_deg) * np.array([1.0, -1.0, -1.0])[None, :]).ravel()


class _GLCamera:
    """One OpenGL pass gives depth and segmentation (MuJoCo's id-colour mode); RGB on request."""

    def __init__(self, compiled: CompiledHouse, camera: CameraSpec, gl: object | None = None):
        if BAD_MUJOCO_GL is not None:
            raise ConfigError("MUJOCO_GL", f"unknown value {BAD_MUJOCO_GL!r} (use egl, osmesa "
                              "or glfw), so sim.backend=egl has no OpenGL; fix MUJOCO_GL or use "
                              "sim.backend=raycast")
        from mujoco import gl_context

        model = compiled.model
        self.w, self.h = camera.width, camera.height
        model.vis.global_.offwidth = max(self.w, 1)
        model.vis.global_.offheight = max(self.h, 1)
        try:
            self.gl = gl if gl is not None else gl_context.GLContext(self.w, self.h)
            self.gl.make_current()
            self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except Exception as exc:  # noqa: BLE001 - GL failures come in many types
            raise PoloError(
                f"sim.backend=egl: OpenGL is not available ({type(exc).__name__}: {exc}); set "
                "MUJOCO_GL=egl before starting Python, or use sim.backend=raycast"
            ) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.mjr.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self.model, self.data = model, compiled.data
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 16)
        self.opt = mujoco.MjvOption()
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = 0
        self.rect = mujoco.MjrRect(0, 0, self.w, self.h)
        mujoco.mjv_updateScene(
            model, self.data, self.opt, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene
        )
        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
            mujoco.mjtRndFlag.mjRND_FOG,
        ):
            self.scene.flags[flag] = False
        # segid + 1 is what the id-colour pass writes; 0 = background
        self.seg_lut = np.full(self.scene.ngeom + 1, -1, dtype=np.int32)
        for i in range(self.scene.ngeom):
            g = self.scene.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                self.seg_lut[g.segid + 1] = compiled.geom_instance[g.objid]
        self._rgb = np.empty((self.h, self.w, 3), dtype=np.uint8)
        self._depth = np.empty((self.h, self.w), dtype=np.float32)
        near = np.float32(model.vis.map.znear * model.stat.extent)
        far = np.float32(model.vis.map.zfar * model.stat.extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        # reversed-Z depth buffer -> metric planar depth: z = d' / (buffer + c')
        self._c = float(np.float32(-0.5) * c - np.float32(0.5))
        self._d = float(np.float32(-0.5) * d)
        self.far = float(far)

    def _set_camera(self, pos: np.ndarray, xmat: np.ndarray) -> None:
        self.data.cam_xpos[0] = pos
        self.data.cam_xmat[0] = xmat
        mujoco.mjv_updateCamera(self.model, self.data, self.cam, self.scene)

    def depth_ids(self, pos: np.ndarray, xmat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.gl.make_current()
        self._set_camera(pos, xmat)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(self._rgb, self._depth, self.rect, self.mjr)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        rgb = self._rgb[::-1].astype(np.int32)  # GL rows start at the bottom
        segid = rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)
        ids = self.seg_lut[np.minimum(segid, len(self.seg_lut) - 1)]
        depth = (self._d / (self._depth[::-1].astype(np.float64) + self._c)).astype(np.float32)
        return depth, ids

    def rgb(self, pos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        self.gl.make_current()
        self._set_camera(pos, xmat)
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(self._rgb, None, self.rect, self.mjr)
        return self._rgb[::-1].copy()

    def close(self) -> None:
        if self.mjr is not None:
            self.gl.make_current()
            self.mjr.free()
            self.mjr = None


class _RayCamera:
    """``mj_multiRay`` per pixel, split over threads (each with its own MjData)."""

    def __init__(
        self,
        compiled: CompiledHouse,
        camera: CameraSpec,
        threads: int,
        pool: ThreadPoolExecutor | None,
    ):
        self.compiled = compiled
        self.rays_cam = pixel_rays_camera(camera).reshape(-1, 3)
        self.height, self.width = camera.height, camera.width
        self.n = len(self.rays_cam)
        self.threads = max(1, min(threads, self.n))
        self.datas = [compiled.data]
        for _ in range(self.threads - 1):
            d = mujoco.MjData(compiled.model)
            mujoco.mj_forward(compiled.model, d)
            self.datas.append(d)
        self.pool = pool
        self.bounds = np.linspace(0, self.n, self.threads + 1).astype(int)
        self.gid = np.empty(self.n, dtype=np.int32)
        self.dist = np.empty(self.n, dtype=np.float64)
        self.cutoff = float(camera.max_depth * np.linalg.norm(self.rays_cam, axis=1).max()) + 0.1

    def _cast(self, k: int, origin: np.ndarray, vec: np.ndarray) -> None:
        a, b = self.bounds[k], self.bounds[k + 1]
        gid, dist = self.gid[a:b], self.dist[a:b]
        mujoco.mj_multiRay(
            self.compiled.model,
            self.datas[k],
            origin,
            vec[a:b].ravel(),
            None,
            1,
            -1,
            gid,
            dist,
            None,
            b - a,
            self.cutoff,
        )

    def depth_ids(self, origin: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vec = np.ascontiguousarray(self.rays_cam @ rot.T)
        if self.threads == 1 or self.pool is None:
            self._cast(0, origin, vec)
        else:
            list(self.pool.map(lambda k: self._cast(k, origin, vec), range(self.threads)))
        # unit-z rays: the ray parameter is the planar depth
        depth = np.where(self.gid >= 0, self.dist, np.inf).astype(np.float32)
        ids = np.where(self.gid >= 0, self.compiled.geom_instance[np.maximum(self.gid, 0)], -1)
        shape = (self.height, self.width)
        return depth.reshape(shape), ids.astype(np.int32).reshape(shape)


# ---------------------------------------------------------------------------------------------
# Simulator


@dataclass
class _HouseState:
    compiled: CompiledHouse
    grid: GridSpec2D
    floor: np.ndarray
    navigable: np.ndarray
    truths: dict[tuple[str, str], EpisodeTruth | None] = field(default_factory=dict)
    start_ok: np.ndarray | None = None  # cells an episode may start from (see start_cells)


class MujocoHouseSim:
    """The ``Simulator`` protocol of :mod:`polo.types` (see the module docstring for the rules)."""

    def __init__(
        self,
        *,
        seed: int = 7,
        camera: CameraSpec | dict | None = None,
        robot_radius: float = 0.17,
        robot_height: float = 1.4,
        forward_step: float = 0.25,
        turn_deg: float = 30.0,
        max_steps: int = 1250,
        backend: str = "egl",
        render_rgb: bool = False,
        raycast_threads: int = 2,
        success_distance: float = 1.0,
        min_start_distance: float = 3.0,
        start_clearance: float = 0.25,
        min_start_area: float = 4.0,
        nav_resolution: float = 0.05,
        goal_categories: list[str] | None = None,
        num_test_houses: int = 12,
        num_test_episodes: int = 200,
        episodes_per_house: int = 10,
        house_cache_size: int = 16,
        min_rooms: int = 5,
        max_rooms: int = 10,
        room_area: tuple[float, float] | list[float] = (14.0, 24.0),
        max_size: float = 20.0,
        min_room_dim: float = 2.6,
        door_width: tuple[float, float] | list[float] = (0.9, 1.2),
        extra_door_prob: float = 0.3,
        clutter: bool = True,
        max_objects_per_receptacle: int = 6,
        min_receptacles: int = 15,
    ):
        if camera is None:
            camera = CameraSpec()
        elif not isinstance(camera, CameraSpec):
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
        check_range("sim.success_distance", success_distance, 0.0, 10.0, lo_open=True)
        check_range("sim.min_start_distance", min_start_distance, 0.0)
        check_range("sim.start_clearance", start_clearance, robot_radius, 2.0)
        check_range("sim.min_start_area", min_start_area, 0.0, 400.0)
        check_range("sim.nav_resolution", nav_resolution, 0.01, 0.5)
        check_range("sim.num_test_houses", num_test_houses, 1)
        check_range("sim.num_test_episodes", num_test_episodes, 1)
        check_range("sim.episodes_per_house", episodes_per_house, 1)
        check_range("sim.house_cache_size", house_cache_size, 1)
        if goal_categories is not None:
            goal_categories = [str(c) for c in goal_categories]
            if not goal_categories:
                raise ConfigError("sim.goal_categories", "empty list; use null for all")
            for c in goal_categories:
                check_choice("sim.goal_categories", c, OBJECT_CATEGORIES)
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
        self.success_distance = float(success_distance)
        self.min_start_distance = float(min_start_distance)
        self.start_clearance = float(start_clearance)
        self.min_start_area = float(min_start_area)
        self.nav_resolution = float(nav_resolution)
        self.goal_categories = tuple(goal_categories) if goal_categories else OBJECT_CATEGORIES
        self.num_test_houses = int(num_test_houses)
        self.num_test_episodes = int(num_test_episodes)
        self.episodes_per_house = int(episodes_per_house)
        self._cache: OrderedDict[int, _HouseState] = OrderedDict()
        self._custom: dict[int, House] = {}
        self._cache_size = int(house_cache_size)
        self._split_houses: dict[str, list[int]] = {}
        self._state: _HouseState | None = None
        self._episode: EpisodeSpec | None = None
        self._truth: EpisodeTruth | None = None
        self._pose = Pose(0.0, 0.0, 0.0)
        self._step = 0
        self._stopped = False
        self._path_length = 0.0
        self._gl: _GLCamera | None = None
        self._gl_context = None
        self._ray: _RayCamera | None = None
        self._pool: ThreadPoolExecutor | None = None

    # -- houses --------------------------------------------------------------------------------

    def load_house(self, house_seed: int) -> _HouseState:
        """Generate + compile (cached) the house ``house_seed`` with its navigability grid."""
        st = self._cache.get(house_seed)
        if st is not None:
            self._cache.move_to_end(house_seed)
            return st
        house = self._custom.get(house_seed) or generate_house(house_seed, self.house_params)
        compiled = compile_house(house)
        compiled.model.cam_fovy[0] = self.camera.vfov_deg
        grid = house_grid(house, self.nav_resolution)
        floor = floor_mask(house, grid)
        nav = navigability(house.obstacles, grid, self.robot_radius, floor)
        st = _HouseState(compiled, grid, floor, nav)
        self._cache[house_seed] = st
        while len(self._cache) > self._cache_size:
            old_seed, old = self._cache.popitem(last=False)
            if self._state is old:  # never evict the live house
                self._cache[old_seed] = old
                self._cache.move_to_end(old_seed, last=False)
                break
        return st

    def register_house(self, house: House) -> None:
        """Use a hand-made (or edited) house for ``house.seed`` instead of a generated one."""
        self._custom[house.seed] = house
        self._cache.pop(house.seed, None)

    def house_for_seed(self, house_seed: int) -> House:
        return self.load_house(house_seed).compiled.house

    def _episode_truth(self, st: _HouseState, goal: str, recp: str) -> EpisodeTruth | None:
        key = (goal, recp)
        if key not in st.truths:
            house = st.compiled.house
            ids = tuple(
                i.instance_id
                for i in house.instances.values()
                if i.kind == Kind.OBJECT
                and i.category == goal
                and i.support_id >= 0
                and house.instances[i.support_id].category == recp
            )
            truth = None
            if ids:
                truth = make_episode_truth(
                    st.compiled,
                    st.grid,
                    st.navigable,
                    st.floor,
                    ids,
                    recp,
                    self.camera,
                    self.success_distance,
                )
                if not truth.success_region.any():
                    truth = None
            st.truths[key] = truth
        return st.truths[key]

    def goal_pairs(self, house: House) -> list[tuple[str, str]]:
        """(goal category, receptacle category) pairs present in a house, sorted."""
        pairs = {
            (i.category, house.instances[i.support_id].category)
            for i in house.instances.values()
            if i.kind == Kind.OBJECT and i.support_id >= 0 and i.category in self.goal_categories
        }
        return sorted(pairs)

    def _make_episode(
        self, split: str, house_seed: int, index: int, used: set[tuple[str, str]] | None = None
    ) -> EpisodeSpec | None:
        st = self.load_house(house_seed)
        rng = np.random.default_rng([int(house_seed), int(index), 0xE9])
        pairs = self.goal_pairs(st.compiled.house)
        order = [pairs[k] for k in rng.permutation(len(pairs))]
        if used:
            order = [p for p in order if p not in used] + [p for p in order if p in used]
        for goal, recp in order:
            truth = self._episode_truth(st, goal, recp)
            if truth is None:
                continue
            ok = (
                st.navigable
                & np.isfinite(truth.geodesic)
                & (truth.geodesic >= self.min_start_distance)
            )
            cells = np.flatnonzero(ok)
            if len(cells) == 0:
                continue
            c = int(cells[rng.integers(len(cells))])
            start_ok = self.start_cells(house_seed).ravel()
            if not start_ok[c]:
                # redrawn among the starts agents can plan from (the first draw is kept when it
                # is one, so those episodes are unchanged)
                cells = cells[start_ok[cells]]
                if len(cells) == 0:
                    continue
                c = int(cells[rng.integers(len(cells))])
            iy, ix = divmod(c, st.grid.nx)
            x, y = st.grid.cell_to_world(iy, ix)
            yaw = float(rng.uniform(-math.pi, math.pi))
            if used is not None:
                used.add((goal, recp))
            return EpisodeSpec(
                episode_id=f"{split}_h{house_seed}_e{index:03d}",
                split=split,
                house_seed=int(house_seed),
                goal_category=goal,
                receptacle_category=recp,
                start=Pose(float(x), float(y), yaw),
                goal_instance_ids=truth.goal_instance_ids,
                shortest_path=float(truth.geodesic[iy, ix]),
            )
        return None

    def start_cells(self, house_seed: int) -> np.ndarray:
        """Cells an episode may start from: at least ``start_clearance`` from every obstacle
        (the planner inflates obstacles by about the robot radius, so a start hugging a wall
        leaves it no free cell), in a connected region of such cells of at least
        ``min_start_area`` m^2 (no start in a pocket the agents cannot leave)."""
        from scipy import ndimage

        st = self.load_house(house_seed)
        if st.start_ok is None:
            clear = navigability(st.compiled.house.obstacles, st.grid, self.start_clearance,
                                 st.floor)
            lab, _ = ndimage.label(clear, structure=np.ones((3, 3), bool))
            area = np.bincount(lab.ravel()) * st.grid.resolution ** 2
            big = area >= self.min_start_area
            big[0] = False
            st.start_ok = clear & big[lab]
        return st.start_ok

    def start_clearance_of(self, episode: EpisodeSpec) -> float:
        """Distance (m) from an episode's start to the nearest obstacle footprint."""
        st = self.load_house(episode.house_seed)
        obs = np.asarray(st.compiled.house.obstacles, dtype=np.float64).reshape(-1, 4)
        if len(obs) == 0:
            return math.inf
        xy = np.array([[episode.start.x, episode.start.y]])
        return float(np.sqrt(disc_clearance_sq(xy, obs).min()))

    def house_episodes(
        self, house_seed: int, count: int = 1, split: str = "custom"
    ) -> list[EpisodeSpec]:
        """``count`` episodes in one given house; PoloError if the house has none."""
        used: set[tuple[str, str]] = set()
        out = []
        for e in range(count):
            ep = self._make_episode(split, house_seed, e, used)
            if ep is None:
                break
            out.append(ep)
        if not out:
            raise PoloError(
                f"sim.seed={house_seed}: this house yields no solvable episode "
                f"(goal categories {list(self.goal_categories)}); try another seed"
            )
        return out

    def episodes(self, split: str, count: int | None = None) -> list[EpisodeSpec]:
        """Deterministic episodes. test: ``num_test_episodes`` over the first
        ``num_test_houses`` solvable houses from seed 10000, round-robin over houses; val/train:
        ``episodes_per_house`` per house from seeds 20000 / 100000. Unsolvable houses are
        skipped deterministically."""
        check_choice("split", split, tuple(SPLIT_SEED_BASE))
        if split == "test":
            total = self.num_test_episodes
            count = total if count is None else min(int(count), total)
            n_houses = self.num_test_houses
        else:
            count = DEFAULT_SPLIT_COUNT[split] if count is None else int(count)
            n_houses = -(-count // self.episodes_per_house)
        if count <= 0:
            return []
        seeds = self._split_houses.setdefault(split, [])
        out: dict[tuple[int, int], EpisodeSpec] = {}
        used: dict[int, set] = {}
        next_seed = SPLIT_SEED_BASE[split] + (
            seeds[-1] - SPLIT_SEED_BASE[split] + 1 if seeds else 0
        )
        for j in range(count):
            if split == "test":
                h, e = j % n_houses, j // n_houses
            else:
                h, e = j // self.episodes_per_house, j % self.episodes_per_house
            while True:
                while h >= len(seeds):
                    seeds.append(next_seed)
                    next_seed += 1
                ep = self._make_episode(split, seeds[h], e, used.setdefault(seeds[h], set()))
                if ep is not None:
                    break
                if e > 0:  # the house is solvable (episode 0 worked): reuse a pair
                    ep = self._make_episode(split, seeds[h], e)
                    break
                del seeds[h]  # unsolvable house: the next seed takes its place
            out[(h, e)] = ep
        if split == "test":
            return [out[(j % n_houses, j // n_houses)] for j in range(count)]
        return [
            out[(j // self.episodes_per_house, j % self.episodes_per_house)] for j in range(count)
        ]

    # -- episode -------------------------------------------------------------------------------

    def reset(self, episode: EpisodeSpec) -> Observation:
        st = self.load_house(episode.house_seed)
        house = st.compiled.house
        for g in episode.goal_instance_ids:
            if g not in house.instances:
                raise PoloError(
                    f"episode {episode.episode_id}: goal instance {g} is not in "
                    f"house {episode.house_seed}"
                )
        key = (episode.goal_category, episode.receptacle_category)
        truth = self._episode_truth(st, *key)
        if truth is None or truth.goal_instance_ids != tuple(episode.goal_instance_ids):
            truth = make_episode_truth(
                st.compiled,
                st.grid,
                st.navigable,
                st.floor,
                tuple(episode.goal_instance_ids),
                episode.receptacle_category,
                self.camera,
                self.success_distance,
            )
        if self._state is not st:
            self._close_cameras()
        self._state = st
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
                origin, _mujoco_cam_xmat(pose.yaw, cam.tilt_deg)
            )
        else:
            depth, ids = self._ray_camera().depth_ids(origin, rot)
        far = ~(depth <= cam.max_depth)
        depth[far] = np.inf
        ids[far] = -1
        rgb = None
        if self.render_rgb:
            rgb = self._gl_camera().rgb(origin, _mujoco_cam_xmat(pose.yaw, cam.tilt_deg))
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

    def _gl_camera(self) -> _GLCamera:
        if self._gl is None:
            self._gl = _GLCamera(self._state.compiled, self.camera, self._gl_context)
            self._gl_context = self._gl.gl
        return self._gl

    def _ray_camera(self) -> _RayCamera:
        if self._ray is None:
            if self.raycast_threads > 1 and self._pool is None:
                self._pool = ThreadPoolExecutor(self.raycast_threads)
            self._ray = _RayCamera(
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
        """Whether ``pose`` (default: the current pose) lies in a success-region cell."""
        p = pose or self._pose
        t = self.truth
        iy, ix = t.grid.world_to_cell(p.x, p.y)
        return bool(t.grid.contains(iy, ix) and t.success_region[int(iy), int(ix)])

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


__all__ = [
    "MujocoHouseSim",
    "CompiledHouse",
    "compile_house",
    "make_episode_truth",
    "navigability",
    "floor_mask",
    "house_grid",
    "geodesic_distance",
    "sweep_disc",
    "disc_is_free",
    "line_of_sight",
]
