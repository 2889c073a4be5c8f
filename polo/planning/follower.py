"""Turn a distance-to-goal field into discrete actions (MOVE_FORWARD / TURN_LEFT / TURN_RIGHT).

Greedy descent over the robot's reachable headings: for each of the headings reachable by turning
(multiples of the turn angle), look one forward step ahead along a collision-free segment and go
toward the heading whose end point is closest to the goal. Used by the oracle (on the ground-truth
geodesic field) and by every map-based agent (on its own planner's field).
"""

from __future__ import annotations

import math

import numpy as np

from polo.types import Action, GridSpec2D, Pose


def sample_field(field: np.ndarray, grid: GridSpec2D, x, y) -> np.ndarray:
    """Field value at world points (nearest cell); outside the grid -> inf."""
    iy, ix = grid.world_to_cell(x, y)
    inside = grid.contains(iy, ix)
    out = np.full(np.shape(x), np.inf)
    out[inside] = field[iy[inside], ix[inside]]
    return out


def sample_mask(mask: np.ndarray, grid: GridSpec2D, x, y) -> np.ndarray:
    """``mask`` at world points (nearest cell); outside the grid -> False."""
    iy, ix = grid.world_to_cell(x, y)
    inside = grid.contains(iy, ix)
    out = np.zeros(np.shape(x), dtype=bool)
    out[inside] = mask[iy[inside], ix[inside]]
    return out


def _turn_toward(heading: int, n: int) -> Action:
    """The turn toward relative heading index ``heading`` of ``n`` (left up to half a turn)."""
    return Action.TURN_LEFT if heading <= n // 2 else Action.TURN_RIGHT


def choose_action(
    field: np.ndarray,
    grid: GridSpec2D,
    pose: Pose,
    *,
    step: float = 0.25,
    turn_deg: float = 30.0,
    samples: int = 6,
    tolerance: float = 1e-3,
    blocked: set[int] | None = None,
    escape: bool = False,
    clearance: tuple[np.ndarray, GridSpec2D] | None = None,
) -> tuple[Action, float]:
    """Best discrete action to descend ``field`` from ``pose``; returns (action, best value).

    A heading is usable when the field is finite at every sample along its forward step (the
    field is inf on untraversable cells) and, with ``clearance`` (a bool mask and its grid, finer
    than the field's: :attr:`polo.planning.planner.PlanningMap.fine_free`), every sample lies on
    a clear cell of it. Ties keep the current heading (no dithering).
    """
    n = max(1, int(round(360.0 / turn_deg)))
    k = np.arange(n)
    yaws = pose.yaw + np.radians(turn_deg) * k
    t = np.linspace(step / samples, step, samples)
    xs = pose.x + np.cos(yaws)[:, None] * t[None, :]
    ys = pose.y + np.sin(yaws)[:, None] * t[None, :]
    vals = sample_field(field, grid, xs, ys)  # [n, samples]
    ok = np.isfinite(vals)
    if clearance is not None:
        mask, cgrid = clearance
        ok &= sample_mask(mask, cgrid, xs, ys)
    end = np.where(ok.all(axis=1), vals[:, -1], np.inf)
    if blocked:
        end[[b % n for b in blocked]] = np.inf
    here = float(sample_field(field, grid, np.array([pose.x]), np.array([pose.y]))[0])
    # turning costs nothing in path length but costs steps: prefer fewer turns on near-ties
    turns = np.minimum(k, n - k)
    key = end + tolerance * turns
    best = int(np.argmin(key))
    if not np.isfinite(end[best]):
        # boxed in: no heading's full step stays on finite field (e.g. pressed against an
        # obstacle inside its inflation margin). Head for the way out: the heading whose step
        # stays finite longest (bump-blocked ones excluded), lower field value on ties; only
        # when every heading is infinite from the first sample, rotate to look around.
        run = np.cumprod(ok, axis=1).sum(axis=1).astype(float)
        if blocked:
            run[[b % n for b in blocked]] = 0
        if run.max() == 0:
            return Action.TURN_LEFT, math.inf
        last = vals[np.arange(n), np.maximum(run.astype(int) - 1, 0)]
        key = -run + 1e-6 * np.where(np.isfinite(last), last, 0.0) + tolerance * 1e-3 * turns
        best = int(np.argmin(key))
        return (Action.MOVE_FORWARD if best == 0 else _turn_toward(best, n)), math.inf
    if best == 0:
        if end[0] < here - tolerance or not np.isfinite(here):
            return Action.MOVE_FORWARD, float(end[0])
        # no forward progress possible: already at a local minimum of the field
        if escape and here > tolerance:
            return Action.MOVE_FORWARD, float(end[0])
        return Action.STOP, here
    return _turn_toward(best, n), float(end[best])


class BumpMemory:
    """Remembers (position, heading) pairs where a forward move collided, so the follower does not
    try the same move again (the map or grid said free, the world said no)."""

    def __init__(self, turn_deg: float = 30.0, cell: float = 0.05):
        self.turn = math.radians(turn_deg)
        self.n = max(1, int(round(2 * math.pi / self.turn)))
        self.cell = cell
        self._blocked: set[tuple[int, int, int]] = set()

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return int(math.floor(x / self.cell)), int(math.floor(y / self.cell))

    def _heading(self, yaw: float) -> int:
        return int(round(yaw / self.turn)) % self.n

    def record(self, pose: Pose) -> None:
        self._blocked.add((*self._key(pose.x, pose.y), self._heading(pose.yaw)))

    def blocked(self, pose: Pose) -> set[int]:
        """Heading indices relative to the current yaw that collided from this cell."""
        kx, ky = self._key(pose.x, pose.y)
        h = self._heading(pose.yaw)
        return {(b - h) % self.n for (x, y, b) in self._blocked if x == kx and y == ky}
