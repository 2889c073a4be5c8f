"""Ground-truth coverage metrics: explored floor area (for E/D) and closely
checked promising area (for CP/D), with their per-step curves (the paper's Figure 3).

Sensing is ground truth: the simulator's depth, instance ids and exact pose. A camera ray
observes the floor columns its horizontal projection passes over, up to its hit (or max range
when there is no return); a cell of a promising surface is checked once a ray hits that
receptacle on that surface within ``checked_distance`` of the camera (a hit is line of sight).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from polo.errors import check_range
from polo.geometry import camera_position, camera_rotation, pixel_rays_camera
from polo.types import CameraSpec, EpisodeTruth, Observation


@njit(cache=True, nogil=True)
def _mark_columns(
    seen, floor, ox, oy, inv_res, cx, cy, dirs, t_start, t_end
):  # pragma: no cover - compiled
    """2D DDA of each ray's horizontal projection from t_start to t_end (planar depth units);
    marks cells in ``seen`` and returns how many newly seen cells are floor."""
    ny, nx = seen.shape
    new_floor = 0
    px = (cx - ox) * inv_res
    py = (cy - oy) * inv_res
    for i in range(dirs.shape[0]):
        t1 = t_end[i]
        t0 = t_start[i]
        if not (t1 > 0.0):
            continue
        if t0 > t1:
            t0 = t1
        gx = dirs[i, 0] * inv_res
        gy = dirs[i, 1] * inv_res
        # clip to the grid
        lo, hi = t0, t1
        for a in range(2):
            p = px if a == 0 else py
            g = gx if a == 0 else gy
            n = nx if a == 0 else ny
            if g == 0.0:
                if p < 0.0 or p >= n:
                    lo, hi = 1.0, 0.0
            else:
                ta = (0.0 - p) / g
                tb = (n - p) / g
                if ta > tb:
                    ta, tb = tb, ta
                if ta > lo:
                    lo = ta
                if tb < hi:
                    hi = tb
        if hi < lo:
            continue
        ax, ay = px + gx * lo, py + gy * lo
        ex, ey = px + gx * hi, py + gy * hi
        ix = min(max(int(math.floor(ax)), 0), nx - 1)
        iy = min(max(int(math.floor(ay)), 0), ny - 1)
        jx = min(max(int(math.floor(ex)), 0), nx - 1)
        jy = min(max(int(math.floor(ey)), 0), ny - 1)
        rx, ry = abs(jx - ix), abs(jy - iy)
        sx = 1 if gx > 0 else -1
        sy = 1 if gy > 0 else -1
        tdx = abs(1.0 / gx) if gx != 0.0 else np.inf
        tdy = abs(1.0 / gy) if gy != 0.0 else np.inf
        if rx > 0:
            tmx = lo + ((ix + 1 - ax) if gx > 0 else (ax - ix)) * tdx
        else:
            tmx = np.inf
        if ry > 0:
            tmy = lo + ((iy + 1 - ay) if gy > 0 else (ay - iy)) * tdy
        else:
            tmy = np.inf
        for _ in range(rx + ry + 1):
            if not seen[iy, ix]:
                seen[iy, ix] = True
                if floor[iy, ix]:
                    new_floor += 1
            if rx == 0 and ry == 0:
                break
            if tmx < tmy:
                ix += sx
                rx -= 1
                tmx = tmx + tdx if rx > 0 else np.inf
            else:
                iy += sy
                ry -= 1
                tmy = tmy + tdy if ry > 0 else np.inf
    return new_floor


class CoverageTracker:
    """Explored floor area and closely checked promising area of one episode.

    Args:
        truth: the episode's ground truth (floor mask on ``truth.grid``, promising surfaces).
        camera: the robot's camera.
        checked_distance: a surface cell counts as checked when hit from at most this far (m,
            camera-to-point distance).
        surface_resolution: cell size (m) of the surface rasters.
        surface_tolerance: a hit counts for a surface when its height is within this (m).
        carve_levels, carve_spacing: coarse-to-fine column marking near the camera, as in
            ``Voxel3DMapper`` (spacing in cells of ``truth.grid``); 0 = every ray from the camera.
    """

    def __init__(
        self,
        truth: EpisodeTruth,
        camera: CameraSpec,
        checked_distance: float,
        surface_resolution: float = 0.05,
        surface_tolerance: float = 0.03,
        carve_levels: int = 2,
        carve_spacing: float = 0.5,
    ):
        check_range("metrics.checked_distance", checked_distance, 0, lo_open=True)
        check_range("metrics.surface_resolution", surface_resolution, 0, lo_open=True)
        check_range("metrics.surface_tolerance", surface_tolerance, 0)
        check_range("metrics.carve_levels", carve_levels, 0, 6)
        check_range("metrics.carve_spacing", carve_spacing, 0, lo_open=True)
        self.truth = truth
        self.camera = camera
        self.checked_distance = float(checked_distance)
        self.surface_tolerance = float(surface_tolerance)
        g = truth.grid
        self._floor = np.ascontiguousarray(truth.floor, dtype=np.bool_)
        self._seen = np.zeros(g.shape, np.bool_)
        self._n_floor_seen = 0
        self._rays = pixel_rays_camera(camera).reshape(-1, 3)
        self._norm = np.linalg.norm(self._rays, axis=1)
        v, u = np.meshgrid(np.arange(camera.height), np.arange(camera.width), indexing="ij")
        level = np.zeros(v.shape, np.int64)
        for k in range(1, int(carve_levels) + 1):
            level[(v % (1 << k) == 0) & (u % (1 << k) == 0)] = k
        t = carve_spacing * g.resolution * camera.fx / (2.0 ** (level + 1))
        t[level >= int(carve_levels)] = 0.0
        self._t_start = t.reshape(-1).astype(np.float64)
        # surface rasters, concatenated
        surfs = tuple(truth.promising_surfaces)
        self._s_id = np.array([s.instance_id for s in surfs], np.int64)
        self._s_lo = np.array([[s.xmin, s.ymin] for s in surfs], np.float64).reshape(-1, 2)
        self._s_hi = np.array([[s.xmax, s.ymax] for s in surfs], np.float64).reshape(-1, 2)
        self._s_z = np.array([s.z for s in surfs], np.float64)
        ext = np.maximum(self._s_hi - self._s_lo, 0.0)
        self._s_n = np.maximum(np.round(ext / surface_resolution), 1).astype(np.int64)  # nx, ny
        self._s_cell = ext[:, 0] * ext[:, 1] / (self._s_n[:, 0] * self._s_n[:, 1])
        counts = self._s_n[:, 0] * self._s_n[:, 1]
        self._s_off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._checked = np.zeros(int(self._s_off[-1]), np.bool_)
        self._cell_area = np.repeat(self._s_cell, counts) if len(surfs) else np.zeros(0)
        self._checked_area = 0.0
        self.promising_area = float(np.sum(ext[:, 0] * ext[:, 1])) if len(surfs) else 0.0
        self.explored_curve: list[float] = []
        self.checked_curve: list[float] = []

    @property
    def explored_area(self) -> float:
        """m^2 of house floor whose column a camera ray observed."""
        return self._n_floor_seen * self.truth.grid.resolution**2

    @property
    def checked_area(self) -> float:
        """m^2 of promising surface closely checked (hit within ``checked_distance``)."""
        return self._checked_area

    @property
    def seen_2d(self) -> np.ndarray:
        return self._seen

    def update(self, obs: Observation) -> None:
        cam = self.camera
        g = self.truth.grid
        rot = camera_rotation(obs.pose.yaw, cam.tilt_deg)
        dirs = self._rays @ rot.T
        origin = camera_position(obs.pose, cam)
        depth = np.asarray(obs.depth, np.float64).reshape(-1)
        finite = np.isfinite(depth) & (depth > 0)
        t_end = np.where(finite, np.minimum(depth, cam.max_depth), cam.max_depth)
        t_end[~(depth > 0)] = 0.0  # invalid (nan / non-positive): nothing observed
        self._n_floor_seen += int(
            _mark_columns(
                self._seen,
                self._floor,
                g.origin_x,
                g.origin_y,
                1.0 / g.resolution,
                origin[0],
                origin[1],
                dirs,
                self._t_start,
                t_end,
            )
        )
        if self._s_id.size:
            self._check_surfaces(obs, dirs, origin, depth, finite)
        self.explored_curve.append(self.explored_area)
        self.checked_curve.append(self._checked_area)

    def _check_surfaces(self, obs, dirs, origin, depth, finite) -> None:
        ids = np.asarray(obs.instance_ids).reshape(-1)
        near = finite & (depth * self._norm <= self.checked_distance) & np.isin(ids, self._s_id)
        idx = np.nonzero(near)[0]
        if idx.size == 0:
            return
        pts = origin + dirs[idx] * depth[idx, None]
        tol = self.surface_tolerance
        match = (
            (ids[idx, None] == self._s_id[None, :])
            & (np.abs(pts[:, 2:3] - self._s_z[None, :]) <= tol)
            & (pts[:, 0:1] >= self._s_lo[None, :, 0] - tol)
            & (pts[:, 0:1] <= self._s_hi[None, :, 0] + tol)
            & (pts[:, 1:2] >= self._s_lo[None, :, 1] - tol)
            & (pts[:, 1:2] <= self._s_hi[None, :, 1] + tol)
        )
        ok = match.any(axis=1)
        if not ok.any():
            return
        s = np.argmax(match[ok], axis=1)
        p = pts[ok]
        ext = self._s_hi[s] - self._s_lo[s]
        n = self._s_n[s]
        rel = (p[:, :2] - self._s_lo[s]) / np.maximum(ext, 1e-9) * n
        cx = np.clip(np.floor(rel[:, 0]).astype(np.int64), 0, n[:, 0] - 1)
        cy = np.clip(np.floor(rel[:, 1]).astype(np.int64), 0, n[:, 1] - 1)
        cells = np.unique(self._s_off[s] + cy * n[:, 0] + cx)
        new = cells[~self._checked[cells]]
        if new.size:
            self._checked[new] = True
            self._checked_area += float(self._cell_area[new].sum())
