"""What a :class:`polo.mapping.voxel_map.Voxel3DMapper` answers: voxel queries (states,
probabilities, the most probable goal voxel), the 2D views the planner and the agents read
(explored, navigable, frontiers) and the 10 cm scoring grid the scorers and POLoNet read."""

from __future__ import annotations

import math

import numpy as np

from polo.errors import check_range
from polo.mapping import _kernels as K
from polo.types import GridSpec2D, ScoringGrid


class MapViews:
    """The read side of the voxel mapper (its arrays are set by ``Voxel3DMapper.reset`` and
    ``update``)."""

    # ------------------------------------------------------------------ voxel queries
    def state(self) -> np.ndarray:
        """int8 [z, y, x]: ScoringGrid.UNKNOWN / FREE / OCCUPIED (a full-grid pass)."""
        lo = self.log_odds_occ
        s = np.zeros(lo.shape, np.int8)
        s[lo < self.thr_free] = ScoringGrid.FREE
        s[lo > self.thr_occ] = ScoringGrid.OCCUPIED
        return s

    def probability(self) -> np.ndarray:
        """float32 [z, y, x] p(v): 0 on free, p0 on unknown (a full-grid pass)."""
        p = (1.0 / (1.0 + np.exp(-(self._dprob + np.float32(self.l0))))).astype(np.float32)
        lo = self.log_odds_occ
        p[lo < self.thr_free] = 0.0
        p[(lo <= self.thr_occ) & (lo >= self.thr_free)] = self.p0
        return p

    def _bbox_slices(self, margin: int = 0) -> tuple[slice, slice] | None:
        y0, y1, x0, x1 = (int(v) for v in self._bbox)
        if y1 < y0:
            return None
        return (
            slice(max(y0 - margin, 0), min(y1 + 1 + margin, self.ny)),
            slice(max(x0 - margin, 0), min(x1 + 1 + margin, self.nx)),
        )

    def occupied_voxels(self, max_points: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Centres (N, 3) and probabilities (N,) of occupied voxels (for the recorder)."""
        spec = self._require()
        sl = self._bbox_slices()
        if sl is None:
            return np.zeros((0, 3)), np.zeros(0, np.float32)
        sub = self.log_odds_occ[:, sl[0], sl[1]]
        iz, iy, ix = np.nonzero(sub > self.thr_occ)
        if max_points is not None and iz.shape[0] > max_points:
            keep = np.linspace(0, iz.shape[0] - 1, int(max_points)).astype(np.int64)
            iz, iy, ix = iz[keep], iy[keep], ix[keep]
        iy = iy + sl[0].start
        ix = ix + sl[1].start
        dl = self._dprob[iz, iy, ix]
        p = (1.0 / (1.0 + np.exp(-(dl + np.float32(self.l0))))).astype(np.float32)
        return spec.voxel_centres(iz, iy, ix), p

    def max_goal_probability(self) -> tuple[float, np.ndarray]:
        """Highest p over observed occupied voxels and that voxel's centre (world xyz).

        Returns ``(0.0, [nan, nan, nan])`` while no voxel is occupied.
        """
        spec = self._require()
        sl = self._bbox_slices()
        if sl is None:
            return 0.0, np.full(3, np.nan)
        # one pass: refresh the columns changed since the last call, then the argmax
        best, iy, ix = K.goal_argmax(
            self.log_odds_occ,
            self._dprob,
            self.thr_occ,
            self._dirty,
            self._colmax,
            self._colarg,
            sl[0].start,
            sl[0].stop,
            sl[1].start,
            sl[1].stop,
        )
        best = float(best)
        if not np.isfinite(best):
            return 0.0, np.full(3, np.nan)
        iz = int(self._colarg[iy, ix])
        p = 1.0 / (1.0 + math.exp(-(best + self.l0)))
        return p, spec.voxel_centres(iz, iy, ix)

    def goal_probability_at(self, xyz) -> float:
        """p of the voxel containing world point ``xyz`` (0.0 outside the grid or not occupied)."""
        spec = self._require()
        iy, ix = (int(i) for i in spec.grid2d().world_to_cell(xyz[0], xyz[1]))
        iz = int(math.floor((float(xyz[2]) - spec.origin_z) / spec.voxel_size))
        if not (spec.grid2d().contains(iy, ix) and 0 <= iz < self.nz):
            return 0.0
        if self.log_odds_occ[iz, iy, ix] <= self.thr_occ:
            return 0.0
        return 1.0 / (1.0 + math.exp(-(float(self._dprob[iz, iy, ix]) + self.l0)))

    # ------------------------------------------------------------------ 2D views
    def explored_2d(self) -> tuple[np.ndarray, GridSpec2D]:
        """bool [y, x] at voxel resolution: a column is explored once any voxel was observed."""
        return self._explored.copy(), self._require().grid2d()

    def navigable_2d(self) -> tuple[np.ndarray, GridSpec2D]:
        """bool [y, x]: no occupied voxel in the obstacle layers (unknown is traversable).

        Not inflated by the robot radius; the planner does that.
        """
        return self._obst <= 0, self._require().grid2d()

    def frontiers_2d(self) -> tuple[np.ndarray, GridSpec2D]:
        """bool [y, x]: explored, obstacle-free cells 4-adjacent to an unexplored cell."""
        spec = self._require()
        out = np.zeros((self.ny, self.nx), np.bool_)
        sl = self._bbox_slices(margin=1)
        if sl is None:
            return out, spec.grid2d()
        e = self._explored[sl]
        free = e & (self._obst[sl] <= 0)
        unexp = ~e
        adj = np.zeros_like(e)
        adj[1:, :] |= unexp[:-1, :]
        adj[:-1, :] |= unexp[1:, :]
        adj[:, 1:] |= unexp[:, :-1]
        adj[:, :-1] |= unexp[:, 1:]
        # cells on the grid border touch the unexplored outside
        adj[0, :] |= sl[0].start == 0
        adj[-1, :] |= sl[0].stop == self.ny
        adj[:, 0] |= sl[1].start == 0
        adj[:, -1] |= sl[1].stop == self.nx
        out[sl] = free & adj
        return out, spec.grid2d()

    # ------------------------------------------------------------------ 10 cm views
    def scoring_grid(self, center_x: float, center_y: float, size: int) -> ScoringGrid:
        """10 cm crop of ``size`` x ``size`` cells around (center_x, center_y), 2x2x2 pooled.

        The crop is aligned to the 10 cm lattice of the global grid (cell ``j`` covers global
        voxels ``2j, 2j+1``), so crops at different centres agree where they overlap; the cell
        containing the centre has index ``size // 2``. Cells outside the global grid are unknown.
        """
        spec = self._require()
        check_range("mapper.scoring_grid.size", size, 1)
        size = int(size)
        res = 2.0 * spec.voxel_size
        jx = int(math.floor((center_x - spec.origin_x) / res))
        jy = int(math.floor((center_y - spec.origin_y) / res))
        x0, y0 = jx - size // 2, jy - size // 2
        zc = (self.nz + 1) // 2
        state = np.empty((zc, size, size), np.int8)
        prob = np.empty((zc, size, size), np.float32)
        K.pool_scoring(
            self.log_odds_occ,
            self._dprob,
            self._explored,
            self.thr_occ,
            self.thr_free,
            self.l0,
            self.p0,
            zc,
            y0,
            x0,
            size,
            size,
            state,
            prob,
        )
        grid = GridSpec2D(spec.origin_x + x0 * res, spec.origin_y + y0 * res, res, size, size)
        return ScoringGrid(state=state, prob=prob, grid=grid)

    def polonet_input(self, center_x: float, center_y: float, size: int) -> np.ndarray:
        """POLoNet input: float32 [15, size, size], -1 unobserved else p(v)."""
        sg = self.scoring_grid(center_x, center_y, size)
        return np.where(sg.state == ScoringGrid.UNKNOWN, np.float32(-1.0), sg.prob)
