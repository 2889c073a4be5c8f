"""POLo scorers (paper eq. 3): exact 3D POLo, POLo-R and POLo-2D.

    POLo(z) = ( sum_{v in V, p(v) < delta} p(v) / d(v, z)
                + beta * sum_{v in V, p(v) >= delta} p(v) / d(v, z) ) * exp(-lambda * d_z)

``V`` is the set of voxels visible from configuration z (a cell with a panoramic camera at
``camera_height``) under the ray set of :mod:`polo.scoring.rayset`; ``d(v, z)`` is the camera to
voxel-centre distance in metres, clamped to at least one voxel; ``d_z`` is the path cost the caller
supplies. :meth:`PoloScorer.sums` returns the two sums (exploration, exploitation) so that beta and
lambda apply after the expensive part (and POLoNet can be trained on them).
"""

from __future__ import annotations

import numba
import numpy as np

from polo.errors import ConfigError, check_choice, check_range
from polo.scoring.kernels import (
    column_major,
    inverse_distances,
    padded_layers,
    support_column_max,
    visibility_sums,
)
from polo.scoring.rayset import (
    MAX_ELEVATIONS,
    RaySet,
    Traces,
    build_traces,
    make_rayset,
    planar_rayset,
)
from polo.types import GridSpec2D, ScoringGrid

BACKENDS = ("numba", "torch")


def sample_candidates(mask: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Up to ``k`` distinct cells (iy, ix) drawn uniformly from the True cells of ``mask``
    (POLo-R: 150 cells among the mapped navigable ones). Fewer if the mask has fewer cells."""
    cells = np.argwhere(np.asarray(mask, bool))
    if len(cells) <= k:
        return cells.astype(np.int64)
    pick = rng.choice(len(cells), size=int(k), replace=False)
    return cells[pick].astype(np.int64)


def check_candidates(grid: ScoringGrid, candidates: np.ndarray) -> np.ndarray:
    """Validate (N, 2) integer cells (iy, ix) inside the grid; returns an int64 copy."""
    c = np.asarray(candidates)
    if c.ndim != 2 or c.shape[1] != 2:
        raise ValueError(f"candidates must have shape (N, 2) of (iy, ix), got {c.shape}")
    if c.size and not np.issubdtype(c.dtype, np.integer):
        if not np.all(np.equal(np.mod(c, 1), 0)):
            raise ValueError("candidates must be integer cells (iy, ix)")
    c = c.astype(np.int64)
    ny, nx = grid.state.shape[1:]
    if c.size and (
        c[:, 0].min() < 0 or c[:, 0].max() >= ny or c[:, 1].min() < 0 or c[:, 1].max() >= nx
    ):
        raise ValueError(f"candidates must lie inside the {ny}x{nx} scoring grid")
    return c


def distance_decay(path_cost: np.ndarray, lambda_: float, n: int) -> np.ndarray:
    """exp(-lambda * d_z); unreachable candidates (path cost inf) get 0."""
    check_range("agent.lambda_", lambda_, 0)
    d = np.asarray(path_cost, np.float64).reshape(-1)
    if d.shape[0] != n:
        raise ValueError(f"path_cost must have shape ({n},), got {np.shape(path_cost)}")
    if np.isnan(d).any() or (d < 0).any():
        raise ValueError("path_cost must be >= 0 (inf for unreachable), without NaN")
    out = np.zeros(n)
    fin = np.isfinite(d)
    out[fin] = np.exp(-float(lambda_) * d[fin])
    return out


def check_delta_above_prior(scorer, p0: float, key: str = "agent.scorer.delta") -> None:
    """POLo's threshold ``delta`` splits the visible voxels into the exploration sum (p < delta)
    and the exploitation sum (p >= delta). The mapper gives every unobserved voxel its prior
    ``p0``, so ``p0 < delta`` must hold or every unknown voxel would count as promising: checked
    where a scorer meets a mapper (the eval and datagen runners). Scorers without an
    exploitation sum (``uses_beta`` false) are not concerned."""
    delta = getattr(scorer, "delta", None)
    if delta is None or not getattr(scorer, "uses_beta", False):
        return
    if not float(p0) < float(delta):
        raise ConfigError(key, f"{delta!r} must be above mapper.p0 ({p0!r}): every unobserved "
                          "voxel has p = p0 and would count as promising (the exploitation sum)")


def combine_sums(explore, exploit, path_cost, beta: float, lambda_: float) -> np.ndarray:
    """eq. 3 from the two sums: (explore + beta * exploit) * exp(-lambda * d_z), float64 (N,)."""
    check_range("agent.beta", beta, 0)
    e = np.asarray(explore, np.float64).reshape(-1)
    return (e + float(beta) * np.asarray(exploit, np.float64).reshape(-1)) * distance_decay(
        path_cost, lambda_, len(e))


_INV_DIST_CACHE: dict[tuple, np.ndarray] = {}


def _inverse_distance_table(
    tr: Traces, n_pad: int, camera_height: float, resolution: float
) -> np.ndarray:
    """The kernel's 1 / distance table for these traces (cached: ~1 MB, built in ~1 ms)."""
    key = (tr.max_offset, tr.layer_order.tobytes(), n_pad, camera_height, resolution)
    hit = _INV_DIST_CACHE.get(key)
    if hit is None:
        hit = inverse_distances(tr.max_offset, tr.layer_order, n_pad, camera_height, resolution)
        if len(_INV_DIST_CACHE) > 8:
            _INV_DIST_CACHE.clear()
        _INV_DIST_CACHE[key] = hit
    return hit


def _check_grid(grid: ScoringGrid) -> None:
    if grid.state.ndim != 3 or grid.state.shape != grid.prob.shape:
        raise ValueError("ScoringGrid.state and .prob must be [Z, Y, X] arrays of one shape")
    if not 1 <= grid.state.shape[0] <= 32:
        raise ValueError(f"the scoring grid must have 1..32 layers, got {grid.state.shape[0]}")


class PoloScorer:
    """Exact POLo (eq. 3) on the 10 cm scoring grid; POLo-R when ``num_candidates`` is set.

    Args:
        delta: probability threshold; visible voxels with p >= delta form the exploitation sum.
        range_m: horizontal ray range in metres.
        camera_height: camera height above the floor in metres.
        n_azimuth: azimuths of the panoramic ray set (multiple of 4).
        n_elevation: elevation rays per azimuth (1..64).
        num_candidates: None = score every candidate the agent passes (POLo exact); k = the agent
            scores k cells sampled uniformly (``sample_candidates``) among mapped navigable cells.
        backend: "numba" (CPU kernel) or "torch" (vectorised, runs on ``device``).
        device: torch device for the torch backend.
        torch_chunk: candidates per torch batch (memory ~ 10 MB x n_azimuth / 64 per candidate).
        elevation_deg: None (protocol v1: a panoramic camera seeing every elevation from -90
            to +90 degrees) or ``[lowest, highest]``: only the elevations the robot's camera can
            cover (``[-57.1, -2.9]`` for the 30 degree tilt and 54 degree vertical field of view),
            so voxels the camera never observes (above it) count in no candidate's sums.
    """

    uses_beta = True  # exploitation sum: p >= delta voxels

    def __init__(
        self,
        *,
        delta: float,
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
        check_range("scorer.delta", delta, 0, 1)
        if elevation_deg is not None:
            try:
                lo, hi = (float(v) for v in elevation_deg)
            except (TypeError, ValueError):
                raise ConfigError("scorer.elevation_deg", f"{elevation_deg!r} is not a [lowest, "
                                  "highest] pair of degrees") from None
            if not -90 <= lo < hi <= 90:
                raise ConfigError("scorer.elevation_deg", f"{elevation_deg!r} must satisfy "
                                  "-90 <= lowest < highest <= 90")
            elevation_deg = (lo, hi)
        self.elevation_deg = elevation_deg
        check_range("scorer.range_m", range_m, 0, lo_open=True)
        check_range("scorer.camera_height", camera_height, 0, lo_open=True)
        check_range("scorer.n_azimuth", n_azimuth, 4)
        if int(n_azimuth) != n_azimuth or int(n_azimuth) % 4:
            raise ConfigError(
                "scorer.n_azimuth",
                f"{n_azimuth!r} must be a multiple of 4 (the ray "
                "set is symmetric under 90-degree rotation)",
            )
        check_range("scorer.n_elevation", n_elevation, 1, MAX_ELEVATIONS)
        if int(n_elevation) != n_elevation:
            raise ConfigError("scorer.n_elevation", f"{n_elevation!r} must be an integer")
        if num_candidates is not None:
            check_range("scorer.num_candidates", num_candidates, 1)
            num_candidates = int(num_candidates)
        check_choice("scorer.backend", backend, BACKENDS)
        check_range("scorer.torch_chunk", torch_chunk, 1)
        self.delta = float(delta)
        self.range_m = float(range_m)
        self.camera_height = float(camera_height)
        self.n_azimuth = int(n_azimuth)
        self.n_elevation = int(n_elevation)
        self.num_candidates = num_candidates
        self.backend = backend
        self.device = device
        self.torch_chunk = int(torch_chunk)

    # -- ray set ----------------------------------------------------------------------------
    def rayset(self, grid: ScoringGrid) -> RaySet:
        """The ray set for this grid's geometry (cached)."""
        return make_rayset(
            n_azimuth=self.n_azimuth,
            n_elevation=self.n_elevation,
            range_m=self.range_m,
            camera_height=self.camera_height,
            resolution=grid.grid.resolution,
            n_layers=grid.state.shape[0],
            elevation_deg=self.elevation_deg,
        )

    def _prepare(self, grid: ScoringGrid) -> tuple[ScoringGrid, RaySet]:
        _check_grid(grid)
        return grid, self.rayset(grid)

    # -- the expensive part -----------------------------------------------------------------
    def visibility(
        self, grid: ScoringGrid, candidates: np.ndarray, with_sums: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(explore, exploit, n_unknown) per candidate, float64/float64/int64 (N,).

        ``with_sums=False``: only ``n_unknown`` is computed (explore and exploit are zeros) on
        the numba backend, which skips the float pass over the visible voxels."""
        grid, rs = self._prepare(grid)
        c = check_candidates(grid, candidates)
        if len(c) == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0, np.int64)
        if self.backend == "torch":
            from polo.scoring.torch_backend import torch_visibility_sums

            return torch_visibility_sums(
                grid, c, rs, self.delta, device=self.device, chunk=self.torch_chunk
            )
        tr = build_traces(rs)
        n_pad = padded_layers(len(tr.layer_order))
        cp, cinfo, unknown, low = column_major(
            np.ascontiguousarray(grid.state, dtype=np.int8),
            np.ascontiguousarray(grid.prob, dtype=np.float32),
            tr.layer_order,
            self.delta,
            n_pad,
        )
        inv_dist = _inverse_distance_table(tr, n_pad, rs.camera_height, float(grid.grid.resolution))
        # dynamic schedule, a few candidates per chunk: their costs differ (range, obstacles)
        n_threads = numba.config.NUMBA_NUM_THREADS
        old_chunk = numba.get_parallel_chunksize()
        numba.set_parallel_chunksize(max(1, min(16, len(c) // (8 * n_threads))))
        try:
            return visibility_sums(
                cp,
                cinfo,
                unknown,
                low,
                np.ascontiguousarray(c[:, 0]),
                np.ascontiguousarray(c[:, 1]),
                tr.offsets16,
                tr.n_steps,
                tr.shift_lo,
                tr.shift_hi,
                tr.layers,
                tr.column_cover,
                inv_dist,
                np.uint64(tr.full_mask),
                n_threads,
                bool(with_sums),
            )
        finally:
            numba.set_parallel_chunksize(old_chunk)

    def sums(self, grid: ScoringGrid, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The exploration and exploitation sums of eq. 3 per candidate, each float64 (N,)."""
        explore, exploit, _ = self.visibility(grid, candidates)
        return explore, exploit

    def score(
        self,
        grid: ScoringGrid,
        candidates: np.ndarray,
        path_cost: np.ndarray,
        beta: float,
        lambda_: float,
    ) -> np.ndarray:
        """POLo(z) = (explore + beta * exploit) * exp(-lambda_ * path_cost) (eq. 3), (N,)."""
        return combine_sums(*self.sums(grid, candidates), path_cost, beta, lambda_)

    def select_candidates(self, mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Every True cell of ``mask`` (POLo exact) or ``num_candidates`` sampled ones (POLo-R)."""
        if self.num_candidates is None:
            return np.argwhere(np.asarray(mask, bool)).astype(np.int64)
        return sample_candidates(mask, self.num_candidates, rng)


COLUMN_PROB = ("max", "support")


def project_to_floor(
    grid: ScoringGrid, floor_is_obstacle: bool = True, column_prob: str = "max"
) -> ScoringGrid:
    """The 2D (one-layer) map of POLo-2D: a column is OCCUPIED if any voxel is, UNKNOWN if all
    are, else FREE. With ``floor_is_obstacle=False`` the bottom layer (the floor surface the depth
    camera hits, which the mapper marks occupied) does not make a column occupied: only what
    stands on the floor does. With it (the behaviour of the committed POLo-2D rows) every column
    whose floor was seen is occupied, so the 2D rays stop at once inside the explored area
    (docs/search.md).

    The column's probability (``column_prob``): ``max``, the maximum over the column (the
    paper's definition); ``support``, the maximum over the voxels an object can rest on: every
    voxel but an occupied one with an occupied voxel directly above it (the inside and the
    vertical faces of furniture and walls, which the receptacle evidence of far views raises
    and a close look seldom reaches: docs/search.md)."""
    if column_prob not in COLUMN_PROB:
        raise ValueError(f"column_prob must be one of {COLUMN_PROB}, got {column_prob!r}")
    st = grid.state
    occ3 = st == ScoringGrid.OCCUPIED
    occ = occ3[0 if floor_is_obstacle else 1:].any(axis=0)
    unk = (st == ScoringGrid.UNKNOWN).all(axis=0)
    state2 = np.full(st.shape[1:], ScoringGrid.FREE, np.int8)
    state2[unk] = ScoringGrid.UNKNOWN
    state2[occ] = ScoringGrid.OCCUPIED
    if column_prob == "max":
        prob2 = grid.prob.max(axis=0).astype(np.float32)
    else:
        prob2 = support_column_max(st, grid.prob, np.int8(ScoringGrid.OCCUPIED))
    g = grid.grid
    return ScoringGrid(
        state=state2[None],
        prob=prob2[None],
        grid=GridSpec2D(g.origin_x, g.origin_y, g.resolution, g.ny, g.nx),
    )


class Polo2DScorer(PoloScorer):
    """POLo-2D: eq. 3 on the floor-plane projection (:func:`project_to_floor`) with a 2D
    panoramic cast (the horizontal rays of the same azimuths on a one-layer grid; distances are
    horizontal). It cannot tell a table from a wall: both block every ray. ``floor_is_obstacle``:
    whether the floor's own layer makes a column occupied; ``column_prob``: which voxels of a
    column give its probability (:func:`project_to_floor`)."""

    def __init__(
        self,
        *,
        delta: float,
        range_m: float,
        n_azimuth: int,
        num_candidates: int | None,
        backend: str,
        device: str,
        torch_chunk: int,
        floor_is_obstacle: bool,
        column_prob: str,
    ) -> None:
        self.floor_is_obstacle = bool(floor_is_obstacle)
        check_choice("agent.scorer.column_prob", column_prob, COLUMN_PROB)
        self.column_prob = str(column_prob)
        super().__init__(
            delta=delta,
            range_m=range_m,
            camera_height=1.0,
            n_azimuth=n_azimuth,
            n_elevation=1,
            num_candidates=num_candidates,
            backend=backend,
            device=device,
            torch_chunk=torch_chunk,
            elevation_deg=None,  # a planar cast
        )

    def rayset(self, grid: ScoringGrid) -> RaySet:
        return planar_rayset(self.n_azimuth, self.range_m / grid.grid.resolution)

    def _prepare(self, grid: ScoringGrid) -> tuple[ScoringGrid, RaySet]:
        _check_grid(grid)
        flat = project_to_floor(grid, self.floor_is_obstacle, self.column_prob)
        return flat, self.rayset(flat)
