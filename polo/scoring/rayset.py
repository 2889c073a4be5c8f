"""The ray set that defines visibility for POLo (paper eq. 3).

A configuration z is a scoring-grid cell (iy, ix) with a panoramic camera at the cell centre,
``camera_height`` above the floor. Everything here is in *cell units* (one unit = one voxel edge
``res``); the camera sits at horizontal position (ix + 0.5, iy + 0.5) and height
``hc = camera_height / res``.

Ray set
-------
A ray is a pair (azimuth a, elevation e):

* Azimuths: ``n_azimuth`` directions (a multiple of 4). For ``a < n_azimuth / 4`` the horizontal
  unit direction is ``(cos(2 pi a / n_azimuth), sin(2 pi a / n_azimuth))`` in (x, y); the other
  three quadrants are these vectors rotated by exactly 90, 180, 270 degrees (``(x, y) -> (-y, x)``,
  no trigonometry), so the set is closed under 90-degree rotation bit for bit.
* Elevations: ``n_elevation`` (<= 64) slopes ``t_e = tan(phi_e)``. The angles are uniform in the
  warped coordinate ``u(phi) = integral of d_max(phi) dphi``, where ``d_max(phi)`` is the farthest
  distance a ray at ``phi`` can travel inside the scoring slab ``0 <= height < n_layers`` and the
  range cylinder (``min(R / cos phi, hc / sin(-phi))`` downwards, ``min(R / cos phi,
  (n_layers - hc) / sin phi)`` upwards). Equal steps in ``u`` give an angular gap proportional to
  the angle one voxel subtends at the farthest point the ray reaches: near-horizontal rays are
  ~1 / R apart (one layer per ray at the 10 m range), steep rays are sparse. With 64 slopes and
  the default slab the gap is about 0.95 voxel at the far end of every ray.

Traversal of one ray
--------------------
The horizontal projection of every ray of azimuth a is the same 2D line from the cell centre. It
is traversed exactly (2D DDA): column c_i is the i-th cell the line enters, over the horizontal
distance interval ``[s_in_i, s_out_i)`` with ``s_in_0 = 0``; crossing times of x and y cell borders
are ``(n + 0.5) / |u_x|`` and ``(n + 0.5) / |u_y|``; when the two are equal the line passes a cell
corner and steps diagonally (the two side cells are only touched at a point and are not visited:
the symmetric choice). The trace ends at the range ``R = range_m / res`` (horizontal distance: the
range is a cylinder; ``s_out`` is clipped to R and columns with ``s_in >= R`` are dropped) or at
the grid border.

In column i the ray of slope t is at height ``hc + t * s``; it occupies the layers
``L(s) = floor(hc + t * s)`` for s in ``[s_in, s_out]``, i.e. every layer between ``L(s_in)`` and
``L(s_out)``, visited upwards for ``t >= 0`` and downwards for ``t < 0``; layers outside
``[0, n_layers)`` are not voxels of the grid (the ray is outside the slab, below the floor or above
the top layer). The ray passes FREE and UNKNOWN voxels and stops at the first
OCCUPIED voxel, which it still reaches. A voxel is visible from z if any ray reaches it; each
counts once.

Because the traces do not depend on the candidate, :func:`build_traces` tabulates, per azimuth and
step, the column offset and a 64-bit mask per layer of the elevation rays that occupy it. The
compiled kernel then marches a bitmask of still-open rays per azimuth (exactly the set above); the
reference implementation (:mod:`polo.scoring.reference`) walks every ray on its own.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

MAX_ELEVATIONS = 64


@dataclass(frozen=True)
class RaySet:
    """Directions and geometry of the panoramic ray set (cell units; see module docstring)."""

    directions: np.ndarray  # float64 (A, 2): horizontal unit vectors (u_x, u_y)
    slopes: np.ndarray  # float64 (E,): tan(elevation), ascending
    camera_height: float  # hc, in cells
    range_cells: float  # R, in cells (horizontal)
    n_layers: int  # Z

    @property
    def n_azimuth(self) -> int:
        return int(self.directions.shape[0])

    @property
    def n_elevation(self) -> int:
        return int(self.slopes.shape[0])

    def directions_3d(self) -> np.ndarray:
        """Unit 3D directions (A, E, 3) in (x, y, z) of every ray (for peers and tests)."""
        u = self.directions[:, None, :]
        t = self.slopes[None, :, None]
        v = np.concatenate(
            [
                np.broadcast_to(u, (self.n_azimuth, self.n_elevation, 2)),
                np.broadcast_to(t, (self.n_azimuth, self.n_elevation, 1)),
            ],
            axis=2,
        )
        return v / np.linalg.norm(v, axis=2, keepdims=True)


def azimuth_directions(n_azimuth: int) -> np.ndarray:
    """Horizontal unit vectors, closed under exact 90-degree rotation (module docstring)."""
    if n_azimuth % 4 != 0 or n_azimuth < 4:
        raise ValueError(f"n_azimuth must be a positive multiple of 4, got {n_azimuth}")
    q = n_azimuth // 4
    ang = 2.0 * np.pi * np.arange(q) / n_azimuth
    c, s = np.cos(ang), np.sin(ang)
    c[0], s[0] = 1.0, 0.0
    quads = [np.stack([c, s], 1), np.stack([-s, c], 1), np.stack([-c, -s], 1), np.stack([s, -c], 1)]
    d = np.concatenate(quads, 0)
    d[d == 0.0] = 0.0  # no negative zeros
    return d


def elevation_slopes(
    n_elevation: int, camera_height: float, range_cells: float, n_layers: int,
    elevation_deg: tuple[float, float] | None = None,
) -> np.ndarray:
    """Slopes tan(phi_e), uniform in the warped angle u(phi) (module docstring), over every
    elevation from -90 to +90 degrees, or only over ``elevation_deg`` = (lowest, highest), e.g. the
    elevations the robot's tilted camera covers."""
    if not 1 <= n_elevation <= MAX_ELEVATIONS:
        raise ValueError(f"n_elevation must be in [1, {MAX_ELEVATIONS}], got {n_elevation}")
    hc, big_r, top = float(camera_height), float(range_cells), float(n_layers) - camera_height
    phi_hi = math.pi / 2 if top > 0 else 0.0
    eps = 1e-6
    lo, hi = -math.pi / 2 + eps, phi_hi - (eps if top > 0 else 0.0)
    if elevation_deg is not None:
        lo = max(lo, math.radians(float(elevation_deg[0])))
        hi = min(hi, math.radians(float(elevation_deg[1])))
        if not lo < hi:
            raise ValueError(f"elevation range {elevation_deg} is empty inside the slab")
    phi = np.linspace(lo, hi, 400_001)
    with np.errstate(divide="ignore"):
        cyl = big_r / np.cos(phi)
        down = hc / np.sin(-phi)
        up = top / np.sin(phi) if top > 0 else np.zeros_like(phi)
    dmax = np.where(phi < 0, np.minimum(cyl, down), np.where(phi > 0, np.minimum(cyl, up), big_r))
    u = np.concatenate([[0.0], np.cumsum(0.5 * (dmax[1:] + dmax[:-1]) * np.diff(phi))])
    targets = (np.arange(n_elevation) + 0.5) / n_elevation * u[-1]
    return np.sort(np.tan(np.interp(targets, u, phi)))


@functools.lru_cache(maxsize=16)
def _cached_rayset(
    n_azimuth: int, n_elevation: int, range_cells: float, camera_height: float, n_layers: int,
    elevation_deg: tuple[float, float] | None = None,
) -> RaySet:
    return RaySet(
        directions=azimuth_directions(n_azimuth),
        slopes=elevation_slopes(n_elevation, camera_height, range_cells, n_layers,
                                elevation_deg),
        camera_height=camera_height,
        range_cells=range_cells,
        n_layers=n_layers,
    )


def make_rayset(
    *,
    n_azimuth: int,
    n_elevation: int,
    range_m: float,
    camera_height: float,
    resolution: float,
    n_layers: int,
    elevation_deg: tuple[float, float] | None = None,
) -> RaySet:
    """The ray set for a grid of ``n_layers`` layers of ``resolution`` metres (cached);
    ``elevation_deg`` limits the elevations (:func:`elevation_slopes`)."""
    return _cached_rayset(
        int(n_azimuth),
        int(n_elevation),
        float(range_m) / resolution,
        float(camera_height) / resolution,
        int(n_layers),
        None if elevation_deg is None else tuple(float(v) for v in elevation_deg),
    )


def planar_rayset(n_azimuth: int, range_cells: float) -> RaySet:
    """Horizontal rays only, on a one-layer grid: the 2D panoramic cast of POLo-2D."""
    return RaySet(
        directions=azimuth_directions(n_azimuth),
        slopes=np.zeros(1),
        camera_height=0.5,
        range_cells=float(range_cells),
        n_layers=1,
    )


@dataclass(frozen=True)
class Traces:
    """Candidate-independent tabulation of the ray set (see module docstring).

    ``offsets[a, i]`` = (dy, dx) of the i-th column of azimuth a (valid for ``i < n_steps[a]``);
    ``cover[a, i, k]`` = bit e set iff elevation ray e occupies layer k in that column;
    ``column_cover[a, i]`` = the rays that have not left the slab for good before column i
    (the kernel drops the others); ``layer_order`` = kc, kc+1, ..., Z-1, kc-1, ..., 0 (the
    order that is upward for the t >= 0 rays and downward for the t < 0 ones, whose bits are
    disjoint); ``s_in``/``s_out`` the horizontal distance interval of each column.
    """

    offsets: np.ndarray  # int64 (A, S, 2)
    n_steps: np.ndarray  # int64 (A,)
    cover: np.ndarray  # uint64 (A, S, Z)
    cover_ordered: np.ndarray  # uint64 (A, S, Z): cover[..., layer_order]
    cover_lo: np.ndarray  # uint8 (A, S, Z): cover_ordered as the bit interval [lo, hi)
    cover_hi: np.ndarray  # uint8 (A, S, Z)
    layers: np.ndarray  # uint32 (A, S): bit j set iff cover_ordered[a, i, j] != 0
    column_cover: np.ndarray  # uint64 (A, S)
    layer_order: np.ndarray  # int64 (Z,)
    s_in: np.ndarray  # float64 (A, S)
    s_out: np.ndarray  # float64 (A, S)
    full_mask: int  # all E bits
    offsets16: np.ndarray  # int16 (A, S, 2): ``offsets``, compact (the kernel streams it)
    shift_lo: np.ndarray  # uint8 (A, S, Z): cover_ordered == (~0 << lo) & (~0 >> (64 - hi))
    shift_hi: np.ndarray  # uint8 (A, S, Z): 64 - hi (63 and 63 for an empty mask: gives 0)
    max_offset: int  # largest |dy| or |dx| of a column


@numba.njit(cache=True)
def _build_traces(directions, slopes, hc, big_r, n_layers, max_steps):
    n_az = directions.shape[0]
    n_el = slopes.shape[0]
    offsets = np.zeros((n_az, max_steps, 2), np.int64)
    n_steps = np.zeros(n_az, np.int64)
    cover = np.zeros((n_az, max_steps, n_layers), np.uint64)
    column_cover = np.zeros((n_az, max_steps), np.uint64)
    s_in_t = np.zeros((n_az, max_steps), np.float64)
    s_out_t = np.zeros((n_az, max_steps), np.float64)
    for a in range(n_az):
        ux = directions[a, 0]
        uy = directions[a, 1]
        inv_x = 1.0 / abs(ux) if ux != 0.0 else np.inf
        inv_y = 1.0 / abs(uy) if uy != 0.0 else np.inf
        step_x = 1 if ux > 0.0 else -1
        step_y = 1 if uy > 0.0 else -1
        cx = 0
        cy = 0
        nx_cross = 0
        ny_cross = 0
        s_in = 0.0
        i = 0
        while s_in < big_r and i < max_steps:
            next_x = (nx_cross + 0.5) * inv_x
            next_y = (ny_cross + 0.5) * inv_y
            s_out = min(next_x, next_y)
            s_end = min(s_out, big_r)
            offsets[a, i, 0] = cy
            offsets[a, i, 1] = cx
            s_in_t[a, i] = s_in
            s_out_t[a, i] = s_end
            col = np.uint64(0)
            for e in range(n_el):
                l0 = math.floor(hc + slopes[e] * s_in)
                l1 = math.floor(hc + slopes[e] * s_end)
                lo = max(min(l0, l1), 0)
                hi = min(max(l0, l1), n_layers - 1)
                bit = np.uint64(1) << np.uint64(e)
                for k in range(lo, hi + 1):
                    cover[a, i, k] |= bit
                # still open unless it left the slab for good before this column: below the
                # floor going down, or above the top going up
                gone = l0 < 0 if slopes[e] < 0.0 else l0 >= n_layers
                if not gone:
                    col |= bit
            column_cover[a, i] = col
            i += 1
            if next_x < next_y:
                cx += step_x
                nx_cross += 1
            elif next_y < next_x:
                cy += step_y
                ny_cross += 1
            else:
                cx += step_x
                cy += step_y
                nx_cross += 1
                ny_cross += 1
            s_in = s_out
        n_steps[a] = i
    return offsets, n_steps, cover, column_cover, s_in_t, s_out_t


@numba.njit(cache=True)
def _intervals(cover_ordered):
    """Each cover mask as a bit interval [lo, hi) (they are contiguous: slopes are sorted and the
    layer a ray occupies is monotone in its slope); ``ok`` is False if one is not."""
    n_az, n_s, n_o = cover_ordered.shape
    lo = np.zeros((n_az, n_s, n_o), np.uint8)
    hi = np.zeros((n_az, n_s, n_o), np.uint8)
    layers = np.zeros((n_az, n_s), np.uint32)
    ok = True
    for a in range(n_az):
        for i in range(n_s):
            lm = np.uint32(0)
            for j in range(n_o):
                m = cover_ordered[a, i, j]
                if m == np.uint64(0):
                    continue
                first = -1
                last = -1
                for e in range(64):
                    if (m >> np.uint64(e)) & np.uint64(1):
                        if first < 0:
                            first = e
                        last = e
                width = last - first + 1
                full = (np.uint64(0xFFFFFFFFFFFFFFFF) >> np.uint64(64 - width)) << np.uint64(first)
                if full != m:
                    ok = False
                lo[a, i, j] = first
                hi[a, i, j] = last + 1
                lm |= np.uint32(1) << np.uint32(j)
            layers[a, i] = lm
    return lo, hi, layers, ok


_TRACE_CACHE: dict[tuple, Traces] = {}


def build_traces(rs: RaySet) -> Traces:
    """Tabulate the traversal of every ray of ``rs`` (cached per ray set)."""
    key = (
        rs.directions.tobytes(),
        rs.slopes.tobytes(),
        rs.camera_height,
        rs.range_cells,
        rs.n_layers,
    )
    hit = _TRACE_CACHE.get(key)
    if hit is not None:
        return hit
    max_steps = int(math.ceil(rs.range_cells * math.sqrt(2.0))) + 4
    offsets, n_steps, cover, column_cover, s_in, s_out = _build_traces(
        rs.directions, rs.slopes, rs.camera_height, rs.range_cells, rs.n_layers, max_steps
    )
    s_max = int(n_steps.max())
    z = rs.n_layers
    kc = min(int(math.floor(rs.camera_height)), z)
    order = np.array(list(range(kc, z)) + list(range(kc - 1, -1, -1)), np.int64)
    cover_ordered = np.ascontiguousarray(cover[:, :s_max][:, :, order])
    lo, hi, layers, ok = _intervals(cover_ordered)
    if not ok:  # cannot happen with sorted slopes; guards the kernel's interval encoding
        raise AssertionError("ray cover masks are not contiguous bit intervals")
    empty = cover_ordered == 0
    shift_lo = np.where(empty, 63, lo).astype(np.uint8)
    shift_hi = np.where(empty, 63, 64 - hi.astype(np.int64)).astype(np.uint8)
    offsets = np.ascontiguousarray(offsets[:, :s_max])
    max_offset = int(np.abs(offsets).max())
    if max_offset > np.iinfo(np.int16).max:
        raise ValueError(f"the ray range spans {max_offset} cells; at most 32767 are supported")
    tr = Traces(
        offsets=offsets,
        n_steps=n_steps,
        cover=np.ascontiguousarray(cover[:, :s_max]),
        cover_ordered=cover_ordered,
        cover_lo=lo,
        cover_hi=hi,
        layers=layers,
        column_cover=np.ascontiguousarray(column_cover[:, :s_max]),
        layer_order=order,
        s_in=s_in[:, :s_max].copy(),
        s_out=s_out[:, :s_max].copy(),
        full_mask=(1 << rs.n_elevation) - 1,
        offsets16=offsets.astype(np.int16),
        shift_lo=np.ascontiguousarray(shift_lo),
        shift_hi=np.ascontiguousarray(shift_hi),
        max_offset=max_offset,
    )
    if len(_TRACE_CACHE) > 16:
        _TRACE_CACHE.clear()
    _TRACE_CACHE[key] = tr
    return tr
