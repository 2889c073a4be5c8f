"""Ground truth: the navigability grid, geodesic distances, line of sight, episode truth.

* Navigability (``EpisodeTruth.navigable``) uses the very rule of motion: a cell centre is
  navigable iff the robot disc there overlaps no obstacle footprint (and lies on the house floor).
* Geodesic distances are an 8-connected Dijkstra on the navigability grid (step cost ``res``,
  diagonal ``sqrt(2) * res``, no corner cutting); it over-estimates Euclidean path length by at
  most ~8% in open space.
* Success region: navigable cells whose centre lies within ``success_distance`` (horizontal) of a
  goal object's centre and whose camera point (cell centre at ``camera.mount_height``) sees the
  object's centre (``mj_multiRay`` against the model, the object's own body excluded).
"""

from __future__ import annotations

import heapq
import math

import mujoco
import numba
import numpy as np

from polo.sim.world import CompiledHouse
from polo.types import CameraSpec, EpisodeTruth, GridSpec2D, House, Kind

GRID_MARGIN = 0.25  # metres of grid around the house footprint


def house_grid(house: House, resolution: float) -> GridSpec2D:
    """The grid of ``resolution`` m cells over the house footprint plus ``GRID_MARGIN``."""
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
    success_cells: str,
) -> EpisodeTruth:
    """Ground truth of one episode (success region, geodesic field, promising surfaces).

    ``success_cells``: ``navigable`` = a STOP succeeds in the success region (cells whose centre
    is navigable); ``any`` = in every cell within the distance that sees a goal (a robot standing
    at the edge of the free space, in a cell whose centre its disc could not take, counts; the
    region and the geodesic field, which choose the episodes, are the same either way)."""
    house = compiled.house
    res = grid.resolution
    success = np.zeros(grid.shape, dtype=bool)
    stop = np.zeros(grid.shape, dtype=bool) if success_cells == "any" else None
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
        near = (wx - c[0]) ** 2 + (wy - c[1]) ** 2 <= success_distance**2
        cand = (navigable[iy0:iy1, ix0:ix1] if stop is None else np.ones_like(near)) & near
        if not cand.any():
            continue
        pts = np.stack([wx[cand], wy[cand], np.full(int(cand.sum()), camera.mount_height)], 1)
        vis = line_of_sight(compiled, c, pts, exclude_instance=g)
        if stop is not None:
            stop[iy0:iy1, ix0:ix1][cand] |= vis
            vis = vis & navigable[iy0:iy1, ix0:ix1][cand]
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
        stop_region=stop,  # a superset of success: its cells before the navigable mask
        goal_positions=goal_pos,
        promising_surfaces=surfaces,
    )
