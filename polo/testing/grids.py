"""Synthetic scoring grids (rooms, walls with doors, furniture, partly unknown) for tests and
benchmarks. Not a simulator: just plausible maps of the shape the mapper produces."""

from __future__ import annotations

import numpy as np

from polo.types import GridSpec2D, ScoringGrid


def synthetic_house_grid(
    seed: int = 0,
    size: int = 192,
    n_layers: int = 15,
    room: int = 45,
    unknown_fraction: float = 0.3,
    p0: float = 0.02,
    resolution: float = 0.1,
) -> tuple[ScoringGrid, np.ndarray]:
    """A ``size`` x ``size`` x ``n_layers`` grid of square rooms (``room`` cells) separated by
    full-height walls with 1 m doors, with tables, shelves and boxes; voxels farther than a
    seeded radius from the centre are unknown (prior ``p0``). Returns the grid and the navigable
    mask (known-free floor cells away from obstacles)."""
    rng = np.random.default_rng(seed)
    z, n = n_layers, size
    occ = np.zeros((z, n, n), bool)
    occ[:, [0, -1], :] = True
    occ[:, :, [0, -1]] = True
    for w in range(room, n, room):
        occ[:, w, :] = True
        occ[:, :, w] = True
    door = 10
    for w in range(room, n, room):
        for r0 in range(0, n, room):
            for axis in (0, 1):
                lo = r0 + rng.integers(3, max(4, room - door - 3))
                if axis == 0:
                    occ[:, w, lo : lo + door] = False
                else:
                    occ[:, lo : lo + door, w] = False
    prob = np.zeros((z, n, n), np.float32)
    for _ in range(int(0.9 * (n / room) ** 2 * 3)):
        kind = rng.integers(3)
        y, x = rng.integers(3, n - 15, size=2)
        h, w = rng.integers(4, 14, size=2)
        if kind == 0:  # table: top at 0.7-0.8 m, four legs
            top = int(rng.integers(6, 8))
            occ[top, y : y + h, x : x + w] = True
            for yy, xx in ((y, x), (y, x + w - 1), (y + h - 1, x), (y + h - 1, x + w - 1)):
                occ[:top, yy, xx] = True
            prob[top, y : y + h, x : x + w] = rng.uniform(0.05, 0.9)
        elif kind == 1:  # shelf: sides and 3 boards
            hi = int(rng.integers(9, min(z, 14)))
            occ[:hi, y : y + h, x] = True
            occ[:hi, y : y + h, x + 3] = True
            for lv in (0, hi // 2, hi - 1):
                occ[lv, y : y + h, x : x + 4] = True
                prob[lv, y : y + h, x : x + 4] = rng.uniform(0.05, 0.7)
        else:  # box / couch
            hi = int(rng.integers(3, 6))
            occ[:hi, y : y + h, x : x + w] = True
    occ[0] |= False
    state = np.where(occ, ScoringGrid.OCCUPIED, ScoringGrid.FREE).astype(np.int8)
    prob[~occ] = 0.0
    prob[occ & (prob == 0)] = rng.uniform(0.0, 0.05, size=int((occ & (prob == 0)).sum()))
    # the unobserved part: outside a radius around the map centre, plus a few blobs
    yy, xx = np.mgrid[0:n, 0:n]
    radius = n * np.sqrt((1.0 - unknown_fraction) / np.pi)  # disc of the known area
    far = np.hypot(yy - n / 2, xx - n / 2) > radius
    for _ in range(6):
        cy, cx = rng.integers(0, n, size=2)
        far |= np.hypot(yy - cy, xx - cx) < rng.integers(5, 15)
    unk = np.broadcast_to(far, (z, n, n)).copy()
    unk[z // 2 :] |= rng.random((z - z // 2, n, n)) < 0.05  # speckles high up
    state[unk] = ScoringGrid.UNKNOWN
    prob[unk] = p0
    obstacle = occ[1 : min(z, 13)].any(axis=0)
    from scipy.ndimage import binary_dilation

    navigable = ~binary_dilation(obstacle, iterations=2) & ~far
    grid = ScoringGrid(state=state, prob=prob, grid=GridSpec2D(0.0, 0.0, resolution, n, n))
    return grid, navigable


def exposed_faces(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (cell units, x y z) of the faces between occupied and non-occupied voxels."""
    occ = state == ScoringGrid.OCCUPIED
    pad = np.pad(occ, 1)
    verts, tris, n = [], [], 0
    for axis, wa in ((0, 2), (1, 1), (2, 0)):  # array axis (z, y, x) -> world axis
        for sign in (-1, 1):
            nb = np.roll(pad, -sign, axis=axis)[1:-1, 1:-1, 1:-1]
            k, y, x = np.nonzero(occ & ~nb)
            base = np.stack([x, y, k], 1).astype(np.float64)
            base[:, wa] += 1.0 if sign > 0 else 0.0
            u, v = [a for a in (0, 1, 2) if a != wa]
            quad = np.repeat(base[:, None, :], 4, 1)
            for ci, (cu, cv) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1))):
                quad[:, ci, u] += cu
                quad[:, ci, v] += cv
            verts.append(quad.reshape(-1, 3))
            idx = n + 4 * np.arange(len(base))[:, None]
            tris.append(np.concatenate([idx + [0, 1, 2], idx + [0, 2, 3]], 0))
            n += 4 * len(base)
    return np.concatenate(verts).astype(np.float32), np.concatenate(tris).astype(np.int32)
