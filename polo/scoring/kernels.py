"""Numba kernel of the POLo visibility sums (paper eq. 3); the ray set is in :mod:`.rayset`.

Per candidate and azimuth the kernel keeps a 64-bit mask of the elevation rays still open and walks
the tabulated columns; in each column it finds the layers an open ray reaches (once per candidate,
via a per-thread bitmask of the layers seen per column) and closes the rays that reach an occupied
voxel. That is exactly the per-ray definition, at the cost of one 2D march per azimuth. The sums
are then taken in one raster pass over the columns in range, with a table of 1 / distance per
(|dy|, |dx|, layer) offset (the distance depends on the offset only).

Performance notes (realistic maps are mostly UNKNOWN, so rays run to the range): the march touches
~80k columns per candidate and the sum ~30k columns x 15 layers, so everything the march reads per
step is compact and streamed (int16 offsets, uint8 interval ends), the per-column map data is one
cache line apart at most (``cinfo``), the per-thread visited masks are 4 bytes per column (cleared
per candidate), and the sums read the probabilities and the distance table sequentially.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir as llvm_ir
from numba import prange
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic

FREE = 1
OCCUPIED = 2
UNKNOWN = 0

# No nnan/ninf: prob may legitimately hold any finite value; comparisons stay IEEE.
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@intrinsic
def _popcount(typingctx, src):
    """Number of set bits of an unsigned integer, as int64 (llvm.ctpop)."""
    sig = numba.types.int64(src)

    def codegen(context, builder, signature, args):
        [v] = args
        fn = builder.module.declare_intrinsic("llvm.ctpop", [v.type])
        r = builder.call(fn, [v])
        return builder.zext(r, llvm_ir.IntType(64)) if v.type.width < 64 else r

    return sig, codegen


def padded_layers(n_layers: int) -> int:
    """Layers per column in the kernel's arrays: a multiple of 8 (vector width)."""
    return max(8, -(-int(n_layers) // 8) * 8)


@numba.njit(parallel=True, cache=True)
def column_major(state, prob, layer_order, delta, n_pad):
    """Per column, in *order space* (index j <-> layer ``layer_order[j]``): the probabilities
    [Y, X, n_pad] (a column is contiguous, zero-padded), ``cinfo`` [Y * X, 2] = (the voxels that
    matter: not FREE, or p != 0 -- FREE voxels with p == 0 neither count nor stop a ray, so the
    kernel skips them; the OCCUPIED ones) and two bitmasks [Y, X]: the UNKNOWN voxels and the
    ones with p < delta (the exploration sum)."""
    nz, ny, nx = state.shape
    n_o = layer_order.shape[0]
    cp = np.zeros((ny, nx, n_pad), np.float32)
    cinfo = np.zeros((ny * nx, 2), np.uint32)
    unknown = np.zeros((ny, nx), np.uint32)
    low = np.zeros((ny, nx), np.uint32)
    for y in prange(ny):
        for x in range(nx):
            bits = np.uint32(0)
            occ = np.uint32(0)
            unk = np.uint32(0)
            lo = np.uint32(0)
            for j in range(n_o):
                k = layer_order[j]
                st = state[k, y, x]
                p = prob[k, y, x]
                cp[y, x, j] = p
                b = np.uint32(1) << np.uint32(j)
                if st != FREE or p != 0.0:
                    bits |= b
                if st == OCCUPIED:
                    occ |= b
                elif st == UNKNOWN:
                    unk |= b
                if p < delta:
                    lo |= b
            cinfo[y * nx + x, 0] = bits
            cinfo[y * nx + x, 1] = occ
            unknown[y, x] = unk
            low[y, x] = lo
    return cp, cinfo, unknown, low


@numba.njit(cache=True)
def inverse_distances(max_offset, layer_order, n_pad, camera_height, resolution):
    """1 / d in 1/metres [|dy|, |dx|, j] with d = max(distance camera -> voxel centre, one voxel)
    (zero in the padding)."""
    n_o = layer_order.shape[0]
    out = np.zeros((max_offset + 1, max_offset + 1, n_pad), np.float64)
    for ay in range(max_offset + 1):
        for ax in range(max_offset + 1):
            h2 = float(ax) * float(ax) + float(ay) * float(ay)
            for j in range(n_o):
                dz = layer_order[j] + 0.5 - camera_height
                out[ay, ax, j] = 1.0 / (max(math.sqrt(h2 + dz * dz), 1.0) * resolution)
    return out


@numba.njit(fastmath=_FASTMATH, inline="always")
def _column_sums16(col_prob, y, x, inv_dist, ady, adx, lm, hm):
    sl = 0.0
    sh = 0.0
    for j in range(16):
        v = np.float64(col_prob[y, x, j]) * inv_dist[ady, adx, j]
        sj = np.uint32(j)
        sl += v if (lm >> sj) & np.uint32(1) else 0.0
        sh += v if (hm >> sj) & np.uint32(1) else 0.0
    return sl, sh


@numba.njit(fastmath=_FASTMATH, inline="always")
def _column_sums(col_prob, y, x, inv_dist, ady, adx, lm, hm):
    sl = 0.0
    sh = 0.0
    for j in range(col_prob.shape[2]):
        v = np.float64(col_prob[y, x, j]) * inv_dist[ady, adx, j]
        sj = np.uint32(j)
        sl += v if (lm >> sj) & np.uint32(1) else 0.0
        sh += v if (hm >> sj) & np.uint32(1) else 0.0
    return sl, sh


@numba.njit(fastmath=_FASTMATH, inline="always")
def _column_terms(col_prob, low, unknown, inv_dist, bits, y, x, y0, x0, n_pad):
    """(explore, exploit, unknown count) of the seen layers ``bits`` of column (y, x)."""
    ady = y - y0 if y >= y0 else y0 - y
    adx = x - x0 if x >= x0 else x0 - x
    lm = bits & low[y, x]
    hm = bits & ~lm
    if n_pad == 16:
        sl, sh = _column_sums16(col_prob, y, x, inv_dist, ady, adx, lm, hm)
    else:
        sl, sh = _column_sums(col_prob, y, x, inv_dist, ady, adx, lm, hm)
    return sl, sh, _popcount(bits & unknown[y, x])


@numba.njit(parallel=True, cache=True, fastmath=_FASTMATH)
def visibility_sums(
    col_prob,
    cinfo,
    unknown,
    low,
    cand_y,
    cand_x,
    offsets,
    n_steps,
    shift_lo,
    shift_hi,
    layers,
    column_cover,
    inv_dist,
    full_mask,
    n_threads,
    with_sums=True,
):
    """Per candidate: (sum p/d over visible voxels with p < delta, same with p >= delta,
    number of visible UNKNOWN voxels), on the order-space arrays of :func:`column_major` and the
    table of :func:`inverse_distances`. ``with_sums=False`` counts the UNKNOWN voxels only (the
    two sums come back as zeros): Max Coverage needs no more, and the count skips the float
    pass over every visible voxel.

    The cover mask of layer ``layer_order[j]`` in column i of azimuth a is
    ``(~0 << shift_lo[a, i, j]) & (~0 >> shift_hi[a, i, j])`` and ``layers[a, i]`` flags the j
    with a non-empty one. The march only marks visible voxels (a per-thread uint32 per column of
    the layers seen): a column with no occupied voxel among the layers it covers needs no ray
    order -- when no ray covering it has closed, it reaches every covered layer, otherwise the
    covered layers with an open ray in their mask. The sums are then taken once per visible
    voxel (the columns seen are also listed, for maps where rays stop early). ``n_threads`` must
    be at least numba's thread count."""
    ny, nx, n_pad = col_prob.shape
    n_o = shift_lo.shape[2]
    n = cand_y.shape[0]
    n_az = offsets.shape[0]
    rmax = inv_dist.shape[0] - 1
    seen = np.zeros((n_threads, ny * nx), np.uint32)
    touched = np.zeros((n_threads, ny * nx), np.int32)
    explore = np.zeros(n, np.float64)
    exploit = np.zeros(n, np.float64)
    n_unknown = np.zeros(n, np.int64)
    zero = np.uint64(0)
    ones = np.uint64(0xFFFFFFFFFFFFFFFF)
    for c in prange(n):
        tid = numba.get_thread_id()
        mine = seen[tid]
        mine[:] = 0
        cells = touched[tid]
        n_touched = 0
        y0 = cand_y[c]
        x0 = cand_x[c]
        for a in range(n_az):
            alive = full_mask
            for i in range(n_steps[a]):
                y = y0 + np.int64(offsets[a, i, 0])
                x = x0 + np.int64(offsets[a, i, 1])
                if y < 0 or y >= ny or x < 0 or x >= nx:
                    break
                cc = column_cover[a, i]
                # drop the rays that have left the slab for good
                alive &= cc
                if alive == zero:
                    break
                cell = y * nx + x
                bits = cinfo[cell, 0] & layers[a, i]
                occ = cinfo[cell, 1] & bits
                counted = mine[cell]
                if occ == 0:
                    new = bits & ~counted
                    if alive != cc and new != 0:
                        # some ray of this column closed earlier: the layers an open one reaches
                        r = np.uint32(0)
                        for j in range(n_o):
                            m = (ones << np.uint64(shift_lo[a, i, j])) & (
                                ones >> np.uint64(shift_hi[a, i, j])
                            )
                            r |= np.uint32((alive & m) != zero) << np.uint32(j)
                        new &= r
                    # branch-free: list the column if it is seen for the first time
                    cells[n_touched] = cell
                    n_touched += (counted == 0) & (new != 0)
                    mine[cell] = counted | new
                else:
                    # ray order matters: layers in order, closing the rays at occupied voxels
                    # (only unseen layers and occupied ones need work)
                    b = bits & (~counted | occ)
                    now = counted
                    while b != 0:
                        j = trailing_zeros(b)
                        b &= b - np.uint32(1)
                        m = (
                            alive
                            & (ones << np.uint64(shift_lo[a, i, j]))
                            & (ones >> np.uint64(shift_hi[a, i, j]))
                        )
                        if m == zero:
                            continue
                        now |= np.uint32(1) << np.uint32(j)
                        if (occ >> np.uint32(j)) & np.uint32(1):
                            alive &= ~m
                            if alive == zero:
                                break
                    if counted == 0 and now != 0:
                        cells[n_touched] = cell
                        n_touched += 1
                    mine[cell] = now
                    if alive == zero:
                        break
        ex = 0.0
        ei = 0.0
        nu = 0
        ya = max(0, y0 - rmax)
        yb = min(ny, y0 + rmax + 1)
        xa = max(0, x0 - rmax)
        xb = min(nx, x0 + rmax + 1)
        # few columns seen (rays stopped early): walk the list; else a raster pass over the
        # range (sequential reads of the probabilities and the distance table)
        if not with_sums:
            for t in range(n_touched):
                cell = cells[t]
                y = cell // nx
                nu += _popcount(mine[cell] & unknown[y, cell - y * nx])
        elif 3 * n_touched < (yb - ya) * (xb - xa):
            for t in range(n_touched):
                cell = cells[t]
                y = cell // nx
                x = cell - y * nx
                sl, sh, su = _column_terms(
                    col_prob, low, unknown, inv_dist, mine[cell], y, x, y0, x0, n_pad
                )
                ex += sl
                ei += sh
                nu += su
        else:
            for y in range(ya, yb):
                for x in range(xa, xb):
                    bits = mine[y * nx + x]
                    if bits == 0:
                        continue
                    sl, sh, su = _column_terms(
                        col_prob, low, unknown, inv_dist, bits, y, x, y0, x0, n_pad
                    )
                    ex += sl
                    ei += sh
                    nu += su
        explore[c] = ex
        exploit[c] = ei
        n_unknown[c] = nu
    return explore, exploit, n_unknown


@numba.njit(parallel=True, cache=True)
def visible_mask(
    state, cand_y, cand_x, offsets, n_steps, cover, column_cover, layer_order, full_mask
):
    """Boolean [N, Z, Y, X] of the voxels visible from each candidate (tests, small grids)."""
    nz, ny, nx = state.shape
    n = cand_y.shape[0]
    n_az = offsets.shape[0]
    out = np.zeros((n, nz, ny, nx), np.bool_)
    zero = np.uint64(0)
    for c in prange(n):
        y0 = cand_y[c]
        x0 = cand_x[c]
        for a in range(n_az):
            alive = full_mask
            for i in range(n_steps[a]):
                y = y0 + offsets[a, i, 0]
                x = x0 + offsets[a, i, 1]
                if y < 0 or y >= ny or x < 0 or x >= nx:
                    break
                alive &= column_cover[a, i]
                if alive == zero:
                    break
                for j in range(layer_order.shape[0]):
                    k = layer_order[j]
                    m = alive & cover[a, i, k]
                    if m == zero:
                        continue
                    out[c, k, y, x] = True
                    if state[k, y, x] == OCCUPIED:
                        alive &= ~m
                        if alive == zero:
                            break
                if alive == zero:
                    break
    return out


@numba.njit(cache=True)
def support_column_max(state, prob, occupied):  # pragma: no cover
    """[y, x] max over z of ``prob`` where the voxel is not ``occupied`` with an ``occupied``
    voxel directly above it (the voxels an object can rest on, and every non-occupied one);
    ``prob`` >= 0. The top layer has nothing above it in the grid: it always counts."""
    nz, ny, nx = state.shape
    out = prob[nz - 1].astype(np.float32)
    for z in range(nz - 1):  # layer by layer: contiguous rows, no branch on the state
        for y in range(ny):
            for x in range(nx):
                covered = (state[z, y, x] == occupied) & (state[z + 1, y, x] == occupied)
                v = np.float32(0.0) if covered else np.float32(prob[z, y, x])
                out[y, x] = max(out[y, x], v)
    return out
