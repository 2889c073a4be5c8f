"""Numba kernels of the voxel mapper: ray carving (3D DDA), per-frame voxel aggregation,
probability update (paper eq. 2) and 10 cm pooling.

All kernels work on flat C-order views of ``[z, y, x]`` arrays and in *grid units* (one unit =
one voxel, grid origin at 0). They are ``nogil`` so a caller may run mapping beside other work.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_INF = np.inf


@njit(cache=True, nogil=True, inline="always")
def _apply_occ(
    occ, f, delta, l_min, l_max, thr_occ, z, y, x, obst_lo, obst_hi, obst, dirty
):  # pragma: no cover - compiled
    old = occ[f]
    new = old + delta
    if new < l_min:
        new = l_min
    elif new > l_max:
        new = l_max
    occ[f] = new
    was = old > thr_occ
    now = new > thr_occ
    if was != now:
        dirty[y, x] = True
        if obst_lo <= z < obst_hi:
            if now:
                obst[y, x] += 1
            else:
                obst[y, x] -= 1


@njit(cache=True, nogil=True)
def _clip_box(px, py, pz, gx, gy, gz, t1, nx, ny, nz, zlo):  # pragma: no cover - compiled
    """Slab clip of the segment p + t g, t in [0, t1], to [0,nx) x [0,ny) x [zlo,nz)."""
    t0 = 0.0
    lo = (0.0, 0.0, zlo)
    hi = (float(nx), float(ny), float(nz))
    p = (px, py, pz)
    g = (gx, gy, gz)
    for a in range(3):
        if g[a] == 0.0:
            if p[a] < lo[a] or p[a] >= hi[a]:
                return 1.0, 0.0
        else:
            ta = (lo[a] - p[a]) / g[a]
            tb = (hi[a] - p[a]) / g[a]
            if ta > tb:
                ta, tb = tb, ta
            if ta > t0:
                t0 = ta
            if tb < t1:
                t1 = tb
    return t0, t1


@njit(cache=True, nogil=True)
def integrate_depth(
    occ,  # float32 flat [nz*ny*nx] occupancy log-odds
    stamp,  # uint8 flat, per-frame marks
    explored,  # bool [ny, nx]
    obst,  # int16 [ny, nx] occupied voxels in obstacle layers
    dirty,  # bool [ny, nx] column needs max-prob recompute
    nz,
    ny,
    nx,
    cam,  # (3,) camera in grid units
    dirs,  # (N, 3) ray directions in grid units per unit of planar depth
    depth,  # (N,) planar depth, inf = no return
    t_start,  # (N,) planar depth where a ray starts carving (0 = at the camera)
    max_range,  # planar
    code_hit,
    code_free,
    l_hit,
    l_miss,
    l_min,
    l_max,
    thr_occ,
    obst_lo,
    obst_hi,
    zlo,  # lower z bound in grid units (slightly below 0: floor returns count in layer 0)
    hit_vox,  # out int64 (N,): flat index of the hit voxel, -1 if none
    bbox,  # in/out int64 (4,): ymin, ymax, xmin, xmax of touched columns
):  # pragma: no cover - compiled
    """Integrate one depth frame: end voxels hit, free space carved along every ray.

    Every voxel is updated at most once per frame and a voxel hit by any ray in the frame is not
    also carved free (OctoMap's insertPointCloud semantics). Returns the number of voxel steps.
    """
    n = depth.shape[0]
    sxy = ny * nx
    cx, cy, cz = cam[0], cam[1], cam[2]
    # pass 1: end voxels (occupied wins over free within a frame)
    for i in range(n):
        hit_vox[i] = -1
        d = depth[i]
        if not (d > 0.0) or d > max_range or d == _INF:
            continue
        px = cx + dirs[i, 0] * d
        py = cy + dirs[i, 1] * d
        pz = cz + dirs[i, 2] * d
        if pz < 0.0 and pz >= zlo:
            pz = 0.0
        if px < 0.0 or py < 0.0 or pz < 0.0 or px >= nx or py >= ny or pz >= nz:
            continue
        ix = min(int(px), nx - 1)
        iy = min(int(py), ny - 1)
        iz = min(int(pz), nz - 1)
        f = iz * sxy + iy * nx + ix
        hit_vox[i] = f
        if stamp[f] != code_hit:
            stamp[f] = code_hit
            explored[iy, ix] = True
            _apply_occ(
                occ, f, l_hit, l_min, l_max, thr_occ, iz, iy, ix, obst_lo, obst_hi, obst, dirty
            )
    # pass 2: free space along the rays
    steps = 0
    for i in range(n):
        d = depth[i]
        if not (d > 0.0):
            continue
        if d > max_range or d == _INF:
            d = max_range
        gx, gy, gz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        t0, t1 = _clip_box(cx, cy, cz, gx, gy, gz, d, nx, ny, nz, zlo)
        if t_start[i] > t0:
            t0 = t_start[i]
        if t1 <= t0:
            continue
        # entry and end points inside the box
        ax = cx + gx * t0
        ay = cy + gy * t0
        az = cz + gz * t0
        ex = cx + gx * t1
        ey = cy + gy * t1
        ez = cz + gz * t1
        ix = min(max(int(math.floor(ax)), 0), nx - 1)
        iy = min(max(int(math.floor(ay)), 0), ny - 1)
        iz = min(max(int(math.floor(az)), 0), nz - 1)
        jx = min(max(int(math.floor(ex)), 0), nx - 1)
        jy = min(max(int(math.floor(ey)), 0), ny - 1)
        jz = min(max(int(math.floor(ez)), 0), nz - 1)
        # touched columns bounding box
        lo_y, hi_y = (iy, jy) if iy <= jy else (jy, iy)
        lo_x, hi_x = (ix, jx) if ix <= jx else (jx, ix)
        if lo_y < bbox[0]:
            bbox[0] = lo_y
        if hi_y > bbox[1]:
            bbox[1] = hi_y
        if lo_x < bbox[2]:
            bbox[2] = lo_x
        if hi_x > bbox[3]:
            bbox[3] = hi_x
        nsteps = abs(jx - ix) + abs(jy - iy) + abs(jz - iz)
        # Amanatides-Woo setup
        if gx > 0.0:
            stx, sx = 1, 1
            tdx = 1.0 / gx
            tmx = t0 + (ix + 1 - ax) * tdx
        elif gx < 0.0:
            stx, sx = -1, -1
            tdx = -1.0 / gx
            tmx = t0 + (ax - ix) * tdx
        else:
            stx, sx = 0, 0
            tdx = _INF
            tmx = _INF
        if gy > 0.0:
            sty, sy = nx, 1
            tdy = 1.0 / gy
            tmy = t0 + (iy + 1 - ay) * tdy
        elif gy < 0.0:
            sty, sy = -nx, -1
            tdy = -1.0 / gy
            tmy = t0 + (ay - iy) * tdy
        else:
            sty, sy = 0, 0
            tdy = _INF
            tmy = _INF
        if gz > 0.0:
            stz, sz = sxy, 1
            tdz = 1.0 / gz
            tmz = t0 + (iz + 1 - az) * tdz
        elif gz < 0.0:
            stz, sz = -sxy, -1
            tdz = -1.0 / gz
            tmz = t0 + (az - iz) * tdz
        else:
            stz, sz = 0, 0
            tdz = _INF
            tmz = _INF
        f = iz * sxy + iy * nx + ix
        # remaining steps per axis: an exhausted axis is never stepped again, so float error
        # cannot walk the traversal out of the box (no bounds checks in the loop)
        rx = abs(jx - ix)
        ry = abs(jy - iy)
        rz = abs(jz - iz)
        if rx == 0:
            tmx = _INF
        if ry == 0:
            tmy = _INF
        if rz == 0:
            tmz = _INF
        # visit nsteps voxels (all but the end voxel)
        for _ in range(nsteps):
            s = stamp[f]
            if s != code_hit and s != code_free:
                stamp[f] = code_free
                explored[iy, ix] = True
                _apply_occ(
                    occ, f, l_miss, l_min, l_max, thr_occ, iz, iy, ix, obst_lo, obst_hi, obst, dirty
                )
            if tmx < tmy:
                if tmx < tmz:
                    ix += sx
                    f += stx
                    rx -= 1
                    tmx = tmx + tdx if rx > 0 else _INF
                else:
                    iz += sz
                    f += stz
                    rz -= 1
                    tmz = tmz + tdz if rz > 0 else _INF
            else:
                if tmy < tmz:
                    iy += sy
                    f += sty
                    ry -= 1
                    tmy = tmy + tdy if ry > 0 else _INF
                else:
                    iz += sz
                    f += stz
                    rz -= 1
                    tmz = tmz + tdz if rz > 0 else _INF
        steps += nsteps
        # a ray that ends without a return (max range or grid exit) also frees its last voxel
        if hit_vox[i] < 0:
            s = stamp[f]
            if s != code_hit and s != code_free:
                stamp[f] = code_free
                explored[iy, ix] = True
                _apply_occ(
                    occ, f, l_miss, l_min, l_max, thr_occ, iz, iy, ix, obst_lo, obst_hi, obst, dirty
                )
    return steps


@njit(cache=True, nogil=True)
def aggregate_hits(hit_vox, s_goal, s_recp, dist, keys, idx):  # pragma: no cover - compiled
    """Group pixels by the voxel they hit: max goal score, max receptacle score, min distance.

    ``keys``/``idx`` are int64 open-addressing hash scratch arrays (size a power of two >= 2 N;
    ``keys`` all -1 on entry, restored on exit). Returns (voxels, s_goal, s_recp, dist).
    """
    n = hit_vox.shape[0]
    mask = keys.shape[0] - 1
    vox = np.empty(n, np.int64)
    used = np.empty(n, np.int64)
    sg = np.empty(n, np.float32)
    sr = np.empty(n, np.float32)
    dd = np.empty(n, np.float32)
    m = 0
    for i in range(n):
        v = hit_vox[i]
        if v < 0:
            continue
        h = (v * 2654435761) & mask
        while True:
            k = keys[h]
            if k == -1:
                keys[h] = v
                idx[h] = m
                used[m] = h
                vox[m] = v
                sg[m] = s_goal[i]
                sr[m] = s_recp[i]
                dd[m] = dist[i]
                m += 1
                break
            if k == v:
                j = idx[h]
                if s_goal[i] > sg[j]:
                    sg[j] = s_goal[i]
                if s_recp[i] > sr[j]:
                    sr[j] = s_recp[i]
                if dist[i] < dd[j]:
                    dd[j] = dist[i]
                break
            h = (h + 1) & mask
    for j in range(m):
        keys[used[j]] = -1
    return vox[:m], sg[:m], sr[:m], dd[:m]


@njit(cache=True, nogil=True)
def apply_prob(
    dprob, vox, delta, no_goal, dl_min, dl_max, dl_cap, dirty, ny, nx
):  # pragma: no cover
    """Paper eq. (2) in log-odds relative to the prior: dl += logit(p(v|o)) - logit(p0), clamped.

    Voxels whose evidence carries no goal detection (``no_goal``) are not raised above
    ``dl_cap`` by this frame (they may stay where earlier frames put them).
    """
    sxy = ny * nx
    for j in range(vox.shape[0]):
        f = vox[j]
        old = dprob[f]
        new = old + delta[j]
        if no_goal[j] and delta[j] > 0.0:
            cap = dl_cap if dl_cap > old else old
            if new > cap:
                new = cap
        if new < dl_min:
            new = dl_min
        elif new > dl_max:
            new = dl_max
        dprob[f] = new
        r = f % sxy
        dirty[r // nx, r % nx] = True


@njit(cache=True, nogil=True)
def goal_argmax(occ, dprob, thr_occ, dirty, colmax, colarg, y0, y1, x0, x1):  # pragma: no cover
    """One pass over the columns [y0, y1) x [x0, x1): recompute the dirty ones (``colmax`` =
    the max relative log-odds over the column's occupied voxels, ``colarg`` its layer; the flag
    is cleared) and return the first (row-major) column of the highest ``colmax``:
    (best, y, x), best = -inf while no voxel is occupied."""
    nz = occ.shape[0]
    best = -np.inf
    by, bx = y0, x0
    for y in range(y0, y1):
        for x in range(x0, x1):
            if dirty[y, x]:
                b = -np.inf
                arg = -1
                for z in range(nz):
                    if occ[z, y, x] > thr_occ and dprob[z, y, x] > b:
                        b = dprob[z, y, x]
                        arg = z
                colmax[y, x] = b
                colarg[y, x] = arg
                dirty[y, x] = False
            v = colmax[y, x]
            if v > best:
                best = v
                by, bx = y, x
    return best, by, bx


@njit(cache=True, nogil=True)
def pool_scoring(
    occ, dprob, explored, thr_occ, thr_free, l0, p0, z_cells, y0, x0, size_y, size_x, state, prob
):  # pragma: no cover - compiled
    """2x2x2 pooling of the 5 cm grid to the 10 cm scoring grid.

    Cell is OCCUPIED if any sub-voxel is occupied, UNKNOWN if all are unknown (or outside the
    grid), else FREE; prob = max p over observed sub-voxels (free ones count 0), p0 if unknown.
    ``y0``/``x0`` are the first 10 cm cell indices of the crop (may be negative). Columns never
    explored are filled without reading the 3D arrays.
    """
    nz, ny, nx = occ.shape
    for ky in range(size_y):
        for kx in range(size_x):
            seen = False
            for dy in range(2):
                y = 2 * (y0 + ky) + dy
                if 0 <= y < ny:
                    for dx in range(2):
                        x = 2 * (x0 + kx) + dx
                        if 0 <= x < nx and explored[y, x]:
                            seen = True
            if not seen:
                for kz in range(z_cells):
                    state[kz, ky, kx] = 0
                    prob[kz, ky, kx] = p0
                continue
            for kz in range(z_cells):
                n_occ = 0
                n_obs = 0
                best = -np.inf
                for dz in range(2):
                    z = 2 * kz + dz
                    if z >= nz:
                        continue
                    for dy in range(2):
                        y = 2 * (y0 + ky) + dy
                        if y < 0 or y >= ny:
                            continue
                        for dx in range(2):
                            x = 2 * (x0 + kx) + dx
                            if x < 0 or x >= nx:
                                continue
                            lo = occ[z, y, x]
                            if lo > thr_occ:
                                n_occ += 1
                                n_obs += 1
                                if dprob[z, y, x] > best:
                                    best = dprob[z, y, x]
                            elif lo < thr_free:
                                n_obs += 1
                if n_occ > 0:
                    state[kz, ky, kx] = 2
                    prob[kz, ky, kx] = 1.0 / (1.0 + math.exp(-(l0 + best)))
                elif n_obs > 0:
                    state[kz, ky, kx] = 1
                    prob[kz, ky, kx] = 0.0
                else:
                    state[kz, ky, kx] = 0
                    prob[kz, ky, kx] = p0
