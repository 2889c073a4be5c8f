"""Episode metrics: Success, SPL, E/D, CP/D, and their aggregates."""

from __future__ import annotations

import math

import numpy as np

from polo.types import EpisodeTruth, Pose

METRIC_KEYS = ("success", "spl", "e_d", "cp_d", "path_length", "steps")
# Habitat's two other ObjectNav measures, in every record since they were added (older records
# lack them; aggregates skip what a record lacks)
HABITAT_KEYS = ("softspl", "distance_to_goal")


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


def distance_to_goal(truth: EpisodeTruth, pose: Pose, reach: float = 0.3) -> float:
    """Habitat's ``distance_to_goal``: the geodesic distance (m) from ``pose`` to the success
    region (the truth's geodesic field at the pose's cell). A pose whose cell the field does not
    reach (the robot pressed against an obstacle) takes the nearest finite value within
    ``reach`` metres plus that offset; inf if there is none."""
    grid, field = truth.grid, truth.geodesic
    iy, ix = (int(v) for v in grid.world_to_cell(pose.x, pose.y))
    if 0 <= iy < field.shape[0] and 0 <= ix < field.shape[1] and np.isfinite(field[iy, ix]):
        return float(field[iy, ix])
    r = max(1, int(math.ceil(reach / grid.resolution)))
    y0, y1 = max(iy - r, 0), min(iy + r + 1, field.shape[0])
    x0, x1 = max(ix - r, 0), min(ix + r + 1, field.shape[1])
    if y0 >= y1 or x0 >= x1:
        return math.inf
    window = field[y0:y1, x0:x1]
    yy, xx = np.mgrid[y0:y1, x0:x1]
    offset = np.hypot(yy - iy, xx - ix) * grid.resolution
    total = np.where(np.isfinite(window) & (offset <= reach + 1e-9), window + offset, np.inf)
    return float(total.min())


def soft_spl(distance_to_goal: float, shortest_path: float, path_length: float) -> float:
    """Habitat's SoftSPL: progress towards the goal, ``max(0, 1 - d_T / d_0)``, weighted by
    path efficiency ``d_0 / max(d_0, path length)``; 1 for an episode that starts at the goal."""
    if shortest_path <= 0:
        return 1.0
    progress = max(0.0, 1.0 - distance_to_goal / shortest_path) if math.isfinite(
        distance_to_goal) else 0.0
    return float(progress * shortest_path / max(shortest_path, path_length))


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
