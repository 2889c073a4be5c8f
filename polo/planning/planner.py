"""Geodesic planning on the agent's own 2D navigable map.

The mapper's navigable map (5 cm, unknown = traversable) is pooled to the planning resolution
(an obstacle anywhere in a cell blocks it), obstacles are inflated by the robot radius, cells the
robot bumped into are added, and the Fast Marching Method (scikit-fmm) gives geodesic distance
fields: from goal cells (to follow) and from the robot (path costs d_z of candidates). Work is
confined to the bounding box of the known map plus a margin, so cost follows the explored area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import skfmm
from scipy import ndimage

from polo.errors import check_range
from polo.types import GridSpec2D, Pose


@dataclass
class PlanningMap:
    """Traversability on the planning grid (a crop of the global lattice)."""

    free: np.ndarray  # bool [Y, X]: the robot centre may be here
    grid: GridSpec2D
    # GeodesicPlanner.fine_clearance: the map's own cells where the robot's disc clears every
    # obstacle, on which the follower checks its steps (``free`` is then the pooling of the fine
    # clearance with the margin: a coarse cell with any such fine cell)
    fine_free: np.ndarray | None = None
    fine_grid: GridSpec2D | None = None
    # GeodesicPlanner.tight_speed: per cell the speed of the distance fields (1 where the robot's
    # disc clears every obstacle by the inflation margin, tight_speed where it clears them by less);
    # None: every free cell at speed 1, the fields in metres
    speed: np.ndarray | None = None


class GeodesicPlanner:
    """FMM planner.

    Args:
        resolution: planning cell size (m); a multiple of the mapper's 2D resolution.
        robot_radius: obstacles are inflated by this (m).
        inflation_margin: extra clearance (m) on top of the radius.
        margin: the planning window extends this far (m) beyond the known map.
        fine_clearance: inflate obstacles at the map's own resolution (not on the pooled cells)
            and plan on the coarse cells any of whose fine cells is free; the follower then checks
            its steps on the fine cells where the robot's disc clears every obstacle
            (:attr:`PlanningMap.fine_free`, no margin).
        tight_speed: None: a cell is free only with the robot's radius plus ``inflation_margin``
            of clearance. A speed in (0, 1]: also the cells that clear the bare radius are free,
            at this speed (their path cost is 1 / tight_speed per metre): a passage the robot
            fits through with less than the margin to spare stays plannable, and paths keep the
            margin wherever it costs no long detour. Pooled first, a
            passage 0.5-0.6 m wide keeps one coarse cell that no 30-degree heading's step stays
            on; planning at the fine resolution itself costs about four times the FMM time.
    """

    def __init__(
        self,
        *,
        resolution: float,
        robot_radius: float,
        inflation_margin: float,
        margin: float,
        fine_clearance: bool,
        tight_speed: float | None,
    ):
        check_range("planner.resolution", resolution, 0, lo_open=True)
        check_range("planner.robot_radius", robot_radius, 0)
        check_range("planner.inflation_margin", inflation_margin, 0)
        check_range("planner.margin", margin, 0)
        if tight_speed is not None:
            check_range("planner.tight_speed", tight_speed, 0, 1, lo_open=True)
        self.resolution = resolution
        self.robot_radius = robot_radius
        self.inflation_margin = inflation_margin
        self.margin = margin
        self.fine_clearance = bool(fine_clearance)
        self.tight_speed = None if tight_speed is None else float(tight_speed)

    # ------------------------------------------------------------------------------------------
    def planning_map(
        self,
        navigable: np.ndarray,
        nav_grid: GridSpec2D,
        known: np.ndarray,
        pose: Pose,
        extra_points: np.ndarray | None = None,
        bumps: np.ndarray | None = None,
    ) -> PlanningMap:
        """Pool, crop and inflate the mapper's navigable map.

        ``known``: explored mask on ``nav_grid`` (defines the window); ``extra_points``: (K, 2)
        world points the window must contain (goals); ``bumps``: (B, 2) world points where the
        robot collided (treated as obstacles).
        """
        f = int(round(self.resolution / nav_grid.resolution))
        if f < 1 or abs(f * nav_grid.resolution - self.resolution) > 1e-6:
            raise ValueError(
                f"planner.resolution {self.resolution} must be a multiple of the map's "
                f"{nav_grid.resolution}"
            )
        # window on the coarse lattice: explored bbox + robot + extras, plus margin
        ys, xs = np.nonzero(known)
        px = [pose.x]
        py = [pose.y]
        if extra_points is not None and len(extra_points):
            px += list(np.asarray(extra_points)[:, 0])
            py += list(np.asarray(extra_points)[:, 1])
        if len(xs):
            wx, wy = nav_grid.cell_to_world(ys, xs)
            px += [wx.min(), wx.max()]
            py += [wy.min(), wy.max()]
        m = self.margin
        cy0, cx0 = nav_grid.world_to_cell(min(px) - m, min(py) - m)
        cy1, cx1 = nav_grid.world_to_cell(max(px) + m, max(py) + m)
        cx0 = int(np.clip(cx0 // f * f, 0, nav_grid.nx))
        cy0 = int(np.clip(cy0 // f * f, 0, nav_grid.ny))
        cx1 = int(np.clip((cx1 // f + 1) * f, 0, nav_grid.nx))
        cy1 = int(np.clip((cy1 // f + 1) * f, 0, nav_grid.ny))
        crop = navigable[cy0:cy1, cx0:cx1]
        ny, nx = crop.shape[0] // f, crop.shape[1] // f
        crop = crop[: ny * f, : nx * f]
        grid = GridSpec2D(
            origin_x=nav_grid.origin_x + cx0 * nav_grid.resolution,
            origin_y=nav_grid.origin_y + cy0 * nav_grid.resolution,
            resolution=self.resolution,
            ny=ny,
            nx=nx,
        )
        if self.fine_clearance and f > 1:
            fine_grid = GridSpec2D(grid.origin_x, grid.origin_y, nav_grid.resolution,
                                   ny * f, nx * f)
            # planned on: the margin's clearance pooled; stepped on: the bare disc's (no margin)
            fine, disc = self._clearance(~crop, fine_grid, pose, bumps,
                                         margins=(self.inflation_margin, 0.0))
            wide = fine.reshape(ny, f, nx, f).any(axis=(1, 3))
            if self.tight_speed is None:
                return PlanningMap(free=wide, grid=grid, fine_free=disc, fine_grid=fine_grid)
            free = disc.reshape(ny, f, nx, f).any(axis=(1, 3))
            return PlanningMap(free=free, grid=grid, fine_free=disc, fine_grid=fine_grid,
                               speed=self._speed(free, wide))
        blocked = ~crop.reshape(ny, f, nx, f).all(axis=(1, 3))
        if self.tight_speed is None:
            return PlanningMap(free=self._clearance(blocked, grid, pose, bumps)[0], grid=grid)
        wide, free = self._clearance(blocked, grid, pose, bumps,
                                     margins=(self.inflation_margin, 0.0))
        return PlanningMap(free=free, grid=grid, speed=self._speed(free, wide))

    def _speed(self, free: np.ndarray, wide: np.ndarray) -> np.ndarray:
        """Speed 1 where the margin clears, ``tight_speed`` on the other free cells."""
        return np.where(wide | ~free, 1.0, self.tight_speed)

    def _clearance(self, blocked: np.ndarray, grid: GridSpec2D, pose: Pose,
                   bumps: np.ndarray | None,
                   margins: tuple[float, ...] | None = None) -> list[np.ndarray]:
        """Per margin (default: the inflation margin alone), the cells of ``grid`` farther than
        robot radius + margin from every blocked cell and bump (the robot's own disc is never
        walled in); one distance transform serves every margin."""
        ny, nx = grid.shape
        blocked = blocked.copy()
        if bumps is not None and len(bumps):
            by, bx = grid.world_to_cell(bumps[:, 0], bumps[:, 1])
            ok = grid.contains(by, bx)
            blocked[by[ok], bx[ok]] = True
        dist = (ndimage.distance_transform_edt(~blocked) * grid.resolution
                if blocked.any() else None)
        # the robot is where it is: never let inflation wall it in
        ry, rx = grid.world_to_cell(pose.x, pose.y)
        yy, xx = np.ogrid[:ny, :nx]
        near = (yy - ry) ** 2 + (xx - rx) ** 2 <= (self.robot_radius / grid.resolution) ** 2
        out = []
        for m in (self.inflation_margin,) if margins is None else margins:
            free = np.ones_like(blocked) if dist is None else dist > self.robot_radius + m
            out.append(free | (near & ~blocked))
        return out

    # ------------------------------------------------------------------------------------------
    def distance_field(self, pmap: PlanningMap, sources: np.ndarray) -> np.ndarray:
        """Geodesic distance (m) from the ``sources`` mask over free cells; inf unreachable."""
        src = sources & pmap.free
        out = np.full(pmap.free.shape, np.inf)
        if not src.any():
            return out
        if src.all():
            out[:] = 0.0
            return out
        phi = np.where(src, -1.0, 1.0)
        phi = np.ma.MaskedArray(phi, mask=~pmap.free)
        try:
            if pmap.speed is None:
                d = skfmm.distance(phi, dx=self.resolution)
            else:
                d = skfmm.travel_time(phi, np.ma.MaskedArray(pmap.speed, mask=~pmap.free),
                                      dx=self.resolution)
        except ValueError:  # no zero contour reachable
            return out
        d = np.ma.filled(d, np.inf).astype(np.float64)
        d[src] = 0.0
        # FMM measures to the zero contour (half a cell outside the sources)
        d[~src & np.isfinite(d)] += 0.5 * self.resolution
        # cells cut off from every source keep phi's sign only: skfmm leaves them masked/large
        reach = ndimage.label(pmap.free)[0]
        ids = np.unique(reach[src])
        d[~np.isin(reach, ids)] = np.inf
        return d

    def sources_near(self, pmap: PlanningMap, points: np.ndarray, radius: float) -> np.ndarray:
        """Cells within ``radius`` (m, horizontal) of any of the (K, 2) world ``points``."""
        g = pmap.grid
        xs, ys = g.cell_to_world(np.arange(g.ny)[:, None], np.arange(g.nx)[None, :])
        mask = np.zeros(g.shape, dtype=bool)
        for px, py in np.asarray(points, dtype=float).reshape(-1, 2):  # few points
            mask |= (xs - px) ** 2 + (ys - py) ** 2 <= radius**2
        return mask


def descend_path(field: np.ndarray, grid: GridSpec2D, x: float, y: float,
                 max_cells: int = 400) -> np.ndarray:
    """Waypoints (K, 2) of steepest descent on ``field`` from (x, y) to its minimum (for
    display: the planned path). Walks 8-neighbours; stops at a local minimum."""
    iy, ix = (int(v) for v in grid.world_to_cell(x, y))
    if not (0 <= iy < grid.ny and 0 <= ix < grid.nx) or not np.isfinite(field[iy, ix]):
        return np.zeros((0, 2))
    pad = np.pad(field, 1, constant_values=np.inf)
    offs = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])
    cells = [(iy, ix)]
    for _ in range(max_cells):  # one step per path cell (short), not per grid cell
        cy, cx = cells[-1]
        nb = pad[cy + 1 + offs[:, 0], cx + 1 + offs[:, 1]]
        k = int(np.argmin(nb))
        if not nb[k] < field[cy, cx]:
            break
        cells.append((cy + offs[k, 0], cx + offs[k, 1]))
    c = np.asarray(cells)
    wx, wy = grid.cell_to_world(c[:, 0], c[:, 1])
    return np.stack([wx, wy], axis=1)
