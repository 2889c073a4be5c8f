"""Where to stand to see a found goal: line of sight through the agent's own voxel map.

The success check of an episode asks for the goal in view from where the robot stopped, not only
for the distance. An object inside a shelf, seen from 2 m under the board above it, is hidden by
that board from 0.7 m, where the approach ends. :func:`line_of_sight` tests camera points
against the occupied voxels of a :class:`ScoringGrid` crop, and :func:`stand_point` picks, near
the found voxel, the closest navigable cell it is in view from (``agent.stop_in_view``).
"""

from __future__ import annotations

import numpy as np

from polo.types import ScoringGrid

SAMPLE_STEP = 0.05  # m between the points sampled along a sight line (half a 10 cm voxel)


def line_of_sight(grid: ScoringGrid, eyes: np.ndarray, target, skip: float = 0.15) -> np.ndarray:
    """bool ``[N]``: the segment from each eye ``(x, y, z)`` to ``target`` crosses no OCCUPIED
    voxel of ``grid``. The last ``skip`` m before the target (the object itself and the surface
    it lies on) do not count; points outside the crop count as clear (unknown there)."""
    eyes = np.asarray(eyes, dtype=float).reshape(-1, 3)
    target = np.asarray(target, dtype=float).reshape(1, 3)
    seg = target - eyes  # [N, 3]
    length = np.linalg.norm(seg, axis=1)
    n = max(int(np.ceil(length.max(initial=0.0) / SAMPLE_STEP)), 1)
    t = np.arange(n + 1, dtype=float) / n  # [S]
    pts = eyes[:, None, :] + t[None, :, None] * seg[:, None, :]  # [N, S, 3]
    near_target = (1.0 - t)[None, :] * length[:, None] < skip  # [N, S]
    iy, ix = grid.grid.world_to_cell(pts[..., 0], pts[..., 1])
    iz = np.floor(pts[..., 2] / grid.grid.resolution).astype(np.int64)
    nz, ny, nx = grid.state.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny) & (iz >= 0) & (iz < nz)
    occ = np.zeros(pts.shape[:2], dtype=bool)
    occ[inside] = grid.state[iz[inside], iy[inside], ix[inside]] == ScoringGrid.OCCUPIED
    return ~(occ & ~near_target).any(axis=1)


def stand_point(grid: ScoringGrid, free, robot_xy, target, eye_height: float,
                reach: float, min_reach: float = 0.25) -> tuple[float, float] | None:
    """The cell nearest the robot, within ``[min_reach, reach]`` m (horizontal) of ``target``,
    from which the camera (at ``eye_height``) has the target in view; None when there is none.

    ``free(x, y) -> bool[N]`` says where the robot may stand (the planning map)."""
    target = np.asarray(target, dtype=float)
    g = grid.grid
    yy, xx = np.mgrid[0:g.ny, 0:g.nx]
    wx, wy = g.cell_to_world(yy, xx)
    d = np.hypot(wx - target[0], wy - target[1])
    ring = (d >= min_reach) & (d <= reach)
    if not ring.any():
        return None
    cx, cy = wx[ring], wy[ring]
    ok = np.asarray(free(cx, cy), dtype=bool)
    if not ok.any():
        return None
    cx, cy = cx[ok], cy[ok]
    eyes = np.stack([cx, cy, np.full(len(cx), float(eye_height))], axis=1)
    seen = line_of_sight(grid, eyes, target)
    if not seen.any():
        return None
    cx, cy = cx[seen], cy[seen]
    k = int(np.argmin(np.hypot(cx - robot_xy[0], cy - robot_xy[1])))
    return float(cx[k]), float(cy[k])
