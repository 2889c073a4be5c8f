"""Baseline scorers of the paper's table: Max Coverage (next-best-view gain) and Max Object
Probability. Same API as :class:`polo.scoring.polo.PoloScorer`."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter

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
        )

    def sums(self, grid: ScoringGrid, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, _, n_unknown = self.visibility(grid, candidates)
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

    def __init__(self, *, reach: float, num_candidates: int | None) -> None:
        check_range("scorer.reach", reach, 0)
        if num_candidates is not None:
            check_range("scorer.num_candidates", num_candidates, 1)
            num_candidates = int(num_candidates)
        self.reach = float(reach)
        self.num_candidates = num_candidates

    def reach_max(self, grid: ScoringGrid) -> np.ndarray:
        """[Y, X]: max p over the voxels within ``reach`` of each cell."""
        col = np.asarray(grid.prob, np.float32).max(axis=0)
        r = int(np.floor(self.reach / grid.grid.resolution + 1e-9))
        yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
        disk = (yy * yy + xx * xx) * grid.grid.resolution**2 <= self.reach**2 + 1e-12
        return maximum_filter(col, footprint=disk, mode="constant", cval=0.0)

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
