"""Scorers: map (scoring grid, candidate cells, path costs) to one score per candidate.

All share ``score(grid, candidates, path_cost, beta, lambda_) -> (N,)``, ``sums(grid,
candidates) -> (explore, exploit)`` and the attribute ``num_candidates``.
"""

from polo.scoring.baselines import GainScorer, MaxProbScorer
from polo.scoring.polo import Polo2DScorer, PoloScorer, project_to_floor, sample_candidates
from polo.scoring.rayset import RaySet, make_rayset

__all__ = [
    "GainScorer",
    "MaxProbScorer",
    "Polo2DScorer",
    "PoloScorer",
    "RaySet",
    "make_rayset",
    "project_to_floor",
    "sample_candidates",
]
