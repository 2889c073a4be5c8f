"""From a :class:`~polo.types.ScoringGrid` to what POLoNet sees and where it is labelled.

* :func:`polonet_input` - the 15 x 192 x 192 input tensor: -1 where a voxel is
  unobserved, else p(v) (0 on free voxels).
* :func:`navigable_cells` - candidate cells: known-free floor columns with nothing occupied between
  ``min_height`` and ``max_height`` (the cells POLo is computed at; they are POLoNet's labels).
* :func:`path_cost_from_center` - geodesic distance (metres) from the crop centre over cells that
  are not blocked (unknown counts as traversable, as for the planner); a cheap path-cost proxy
  stored with every data pair for the decision-regret evaluation.
"""

from __future__ import annotations

import numpy as np

from polo.types import ScoringGrid


def polonet_input(grid: ScoringGrid, out: np.ndarray | None = None) -> np.ndarray:
    """float32 ``[Z, Y, X]``: -1 where ``state == UNKNOWN``, 0 where FREE, else ``prob``."""
    state = grid.state
    res = np.where(state == ScoringGrid.UNKNOWN, np.float32(-1.0), grid.prob.astype(np.float32))
    res[state == ScoringGrid.FREE] = 0.0
    if out is not None:
        out[...] = res
        return out
    return res


def _layer_range(grid: ScoringGrid, min_height: float, max_height: float) -> tuple[int, int]:
    res = grid.grid.resolution
    lo = int(round(min_height / res))
    hi = int(round(max_height / res))
    return max(lo, 0), min(max(hi, lo + 1), grid.state.shape[0])


def obstacle_mask(grid: ScoringGrid, *, min_height: float = 0.1,
                  max_height: float = 1.5) -> np.ndarray:
    """bool ``[Y, X]``: some voxel between ``min_height`` and ``max_height`` is OCCUPIED."""
    lo, hi = _layer_range(grid, min_height, max_height)
    return (grid.state[lo:hi] == ScoringGrid.OCCUPIED).any(axis=0)


def navigable_mask(grid: ScoringGrid, *, min_height: float = 0.1,
                   max_height: float = 1.5) -> np.ndarray:
    """bool ``[Y, X]``: the layer just above the floor is known FREE and no voxel up to
    ``max_height`` is OCCUPIED (a mapped, navigable 10 cm cell)."""
    lo, _ = _layer_range(grid, min_height, max_height)
    return (grid.state[lo] == ScoringGrid.FREE) & ~obstacle_mask(
        grid, min_height=min_height, max_height=max_height)


def navigable_cells(grid: ScoringGrid, *, stride: int = 1, offset: tuple[int, int] = (0, 0),
                    min_height: float = 0.1, max_height: float = 1.5) -> np.ndarray:
    """int64 ``(N, 2)`` ``(iy, ix)`` of navigable cells on a ``stride`` lattice shifted by
    ``offset`` (``stride=1``: every navigable cell)."""
    mask = navigable_mask(grid, min_height=min_height, max_height=max_height)
    if stride > 1:
        lattice = np.zeros_like(mask)
        lattice[offset[0] % stride::stride, offset[1] % stride::stride] = True
        mask &= lattice
    return np.argwhere(mask).astype(np.int64)


def path_cost_from_center(grid: ScoringGrid, *, min_height: float = 0.1,
                          max_height: float = 1.5) -> np.ndarray:
    """float32 ``[Y, X]`` geodesic distance in metres from the crop centre (inf: unreachable).

    Fast marching (scikit-fmm) over cells without obstacles; falls back to the Euclidean distance
    when the centre itself is blocked or scikit-fmm is unavailable.
    """
    ny, nx = grid.state.shape[1:]
    res = grid.grid.resolution
    cy, cx = ny // 2, nx // 2
    yy, xx = np.mgrid[0:ny, 0:nx]
    euclid = (np.hypot(yy - cy, xx - cx) * res).astype(np.float32)
    blocked = obstacle_mask(grid, min_height=min_height, max_height=max_height)
    if blocked[cy, cx]:
        return euclid
    try:
        import skfmm
    except ImportError:  # pragma: no cover - scikit-fmm is a declared dependency
        return euclid
    phi = np.ones((ny, nx))
    phi[cy, cx] = -1.0
    try:
        d = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=res)
    except ValueError:  # everything around the centre blocked
        return euclid
    out = np.full((ny, nx), np.inf, dtype=np.float32)
    valid = ~np.ma.getmaskarray(d)
    out[valid] = np.asarray(d)[valid] + 0.5 * res  # skfmm measures to the zero contour
    out[cy, cx] = 0.0
    return out


def promising_neighbourhood(grid: ScoringGrid, delta: float, radius: float) -> np.ndarray:
    """bool ``[Y, X]``: cells within ``radius`` metres of a column holding a voxel with
    ``p >= delta`` (where exploitation lives)."""
    from scipy import ndimage

    promising = (grid.prob >= delta).any(axis=0)
    if not promising.any():
        return promising
    r = radius / grid.grid.resolution
    return ndimage.distance_transform_edt(~promising) <= r
