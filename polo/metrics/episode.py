"""Episode metrics: Success, SPL, E/D, CP/D, and their aggregates."""

from __future__ import annotations

import math

import numpy as np

from polo.types import EpisodeTruth, Pose

METRIC_KEYS = ("success", "spl", "e_d", "cp_d", "path_length", "steps")


def is_success(truth: EpisodeTruth, pose: Pose, called_stop: bool) -> bool:
    """STOP called at a pose inside the success region (within the success distance of a goal
    instance with line of sight from the camera; the simulator rasterises that region), or
    inside ``truth.stop_region`` where the simulator made one (``sim.success_cells=any``)."""
    if not called_stop:
        return False
    iy, ix = truth.grid.world_to_cell(pose.x, pose.y)
    if not bool(truth.grid.contains(iy, ix)):
        return False
    return bool(truth.stop_cells[int(iy), int(ix)])


def spl(success: bool, shortest_path: float, path_length: float) -> float:
    """Success weighted by path length: S * l / max(p, l)."""
    if not success:
        return 0.0
    denom = max(path_length, shortest_path)
    return 1.0 if denom <= 0 else float(shortest_path / denom)


def per_distance(amount: float, path_length: float) -> float:
    """E/D and CP/D: an area per metre travelled (0 when the robot never moved)."""
    return float(amount / path_length) if path_length > 1e-9 else 0.0


def mean_ci95(values) -> tuple[float, float]:
    """Mean and the half-width of a 95% confidence interval (Student t)."""
    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], dtype=float)
    n = x.size
    if n == 0:
        return float("nan"), float("nan")
    if n == 1:
        return float(x[0]), float("nan")
    from scipy import stats

    sem = x.std(ddof=1) / math.sqrt(n)
    return float(x.mean()), float(stats.t.ppf(0.975, n - 1) * sem)


def aggregate(results: list[dict], keys=METRIC_KEYS) -> dict:
    """Per-metric mean and 95% CI over episodes: ``{key: {"mean": m, "ci95": h}, "n": N}``."""
    out: dict = {"n": len(results)}
    for k in keys:
        m, h = mean_ci95([float(r[k]) for r in results if k in r])
        out[k] = {"mean": m, "ci95": h}
    return out
