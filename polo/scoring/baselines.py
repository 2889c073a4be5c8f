"""Baseline scorers of the paper's table: Max Coverage (next-best-view gain) and Max Object
Probability. Same API as :class:`polo.scoring.polo.PoloScorer`."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d

from polo.errors import check_range
from polo.scoring.polo import PoloScorer, check_candidates, combine_sums
from polo.types import ScoringGrid


def _single_sum_score(
    self,
    grid: ScoringGrid,
    candidates: np.ndarray,
    path_cost: np.ndarray,
    beta: float = 0.0,
    lambda_: float = 0.0,
) -> np.ndarray:
    """score() of the one-sum baselines: first sum * exp(-lambda d_z); beta is ignored."""
    first, _ = self.sums(grid, candidates)
    return combine_sums(first, np.zeros_like(first), path_cost, 0.0, lambda_)


class GainScorer(PoloScorer):
    """Max Coverage: Gain(z) = |visible UNKNOWN voxels| * exp(-lambda * d_z) (next-best-view).

    Visibility is POLo's (same ray set and kernel); ``beta`` is ignored. ``sums`` returns
    (gain, zeros) so the POLo-shaped API holds."""

    uses_beta = False  # one sum: the unknown-voxel count

    def __init__(
        self,
        *,
        range_m: float,
        camera_height: float,
        n_azimuth: int,
        n_elevation: int,
        num_candidates: int | None,
        backend: str,
        device: str,
        torch_chunk: int,
        elevation_deg: list[float] | None,
    ) -> None:
        super().__init__(
            delta=0.5,
            range_m=range_m,
            camera_height=camera_height,
            n_azimuth=n_azimuth,
            n_elevation=n_elevation,
            num_candidates=num_candidates,
            backend=backend,
            device=device,
            torch_chunk=torch_chunk,
            elevation_deg=elevation_deg,
        )

    def sums(self, grid: ScoringGrid, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, _, n_unknown = self.visibility(grid, candidates, with_sums=False)
        gain = n_unknown.astype(np.float64)
        return gain, np.zeros_like(gain)

    score = _single_sum_score


class MaxProbScorer:
    """Max Object Probability: the goal is the most probable voxel. A candidate scores the
    highest p among voxels within ``reach`` metres (horizontal, cell centre to cell centre) of
    it, times exp(-lambda * d_z), so the argmax is a cell next to the most probable voxel.
    ``sums`` returns (max p within reach, zeros); ``beta`` is ignored.

    Args:
        reach: horizontal radius in metres.
        num_candidates: as for PoloScorer (None = every candidate passed).
    """

    uses_beta = False  # one sum: the reach max

    def __init__(self, *, reach: float, num_candidates: int | None) -> None:
        check_range("scorer.reach", reach, 0)
        if num_candidates is not None:
            check_range("scorer.num_candidates", num_candidates, 1)
            num_candidates = int(num_candidates)
        self.reach = float(reach)
        self.num_candidates = num_candidates

    def disk(self, resolution: float) -> np.ndarray:
        """bool [2r+1, 2r+1]: the cell offsets within ``reach`` (centre to centre)."""
        r = int(np.floor(self.reach / resolution + 1e-9))
        yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
        return (yy * yy + xx * xx) * resolution**2 <= self.reach**2 + 1e-12

    def reach_max(self, grid: ScoringGrid) -> np.ndarray:
        """[Y, X]: max p over the voxels within ``reach`` of each cell (0 beyond the grid).

        The disk is taken row by row: each row of it is a run of cells, so the max over the
        disk is the max, over its rows, of a 1D running max (one per distinct run length) moved
        to that row's offset -- the same maxima as ``maximum_filter`` with the disk footprint,
        in O(rows) passes instead of O(disk area)."""
        col = np.asarray(grid.prob, np.float32).max(axis=0)
        disk = self.disk(grid.grid.resolution)
        r = disk.shape[0] // 2
        ny, nx = col.shape
        out = np.zeros_like(col)  # p >= 0, so 0 is also the value beyond the grid
        runs: dict[int, np.ndarray] = {}
        for dy in range(-r, r + 1):
            w = int(disk[dy + r].sum()) // 2  # the row covers dx in [-w, w]
            if w not in runs:
                runs[w] = maximum_filter1d(col, size=2 * w + 1, axis=1, mode="constant", cval=0.0)
            run = runs[w]
            # out[y] = max(out[y], run[y + dy]) where y + dy is inside the grid
            if dy >= 0:
                np.maximum(out[: ny - dy], run[dy:], out=out[: ny - dy])
            else:
                np.maximum(out[-dy:], run[: ny + dy], out=out[-dy:])
        return out

    def sums(self, grid: ScoringGrid, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = check_candidates(grid, candidates)
        best = self.reach_max(grid)[c[:, 0], c[:, 1]].astype(np.float64)
        return best, np.zeros_like(best)

    score = _single_sum_score

    def select_candidates(self, mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.num_candidates is None:
            return np.argwhere(np.asarray(mask, bool)).astype(np.int64)
        from polo.scoring.polo import sample_candidates

        return sample_candidates(mask, self.num_candidates, rng)
