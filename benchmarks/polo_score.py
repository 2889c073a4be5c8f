"""Benchmark: POLo exact (paper eq. 3) on a 192 x 192 x 15 grid, 10 m range.

Times our numba scorer for 150 candidates (POLo-R) and for every navigable cell (dense POLoNet
labels), side by side in the same run with two peers computing the same definition on the same ray
set (640 azimuths x 64 elevations):

* ``torch_marcher``: the plain vectorised PyTorch ray-marcher a user would write first: fixed-step
  sampling (half a voxel) along every ray, torch ops only, first occupied sample stops the ray.
* ``open3d``: Open3D's RaycastingScene (Embree) casting the same rays against the occupied voxels
  as a triangle mesh (their exposed faces), then collecting the voxels passed up to the hit by
  fixed-step sampling, plus the hit voxel.

It also times ours on *real* agent maps, which are what the agents score (the speed target asks
for the targets there): the mapper's scoring grid snapshot from the simulator after 30 (early:
~95% of the voxels UNKNOWN) and 150 steps of an FBE episode, 150 candidates and every free column
of the crop (dense). The synthetic map (~34% unknown) lets rays stop early and flatters the
scorer; realistic maps let nearly every ray run to the 10 m range.

Peers are slow, so they are timed on a subset of candidates and extrapolated (printed as such).
Agreement with the peers is the relative difference of the two sums on that subset. Also reports
the coverage of the ray set against an exact per-voxel line of sight on a small crop.

    python benchmarks/polo_score.py            # full
    python benchmarks/polo_score.py --quick    # fewer repeats and peer candidates
    python benchmarks/polo_score.py --no-real  # skip the simulator (synthetic map only)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
import torch

from polo.scoring import PoloScorer, sample_candidates
from polo.scoring.kernels import visible_mask
from polo.scoring.rayset import RaySet, build_traces
from polo.scoring.reference import line_of_sight_set
from polo.testing import config_node, make
from polo.testing.grids import exposed_faces, synthetic_house_grid
from polo.types import GridSpec2D, ScoringGrid


def _timed(fn, repeats: int) -> tuple[float, float, object]:
    """Best wall time, the process CPU time of that run, and the result."""
    best, cpu, out = math.inf, math.inf, None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall = time.perf_counter() - t0
        if wall < best:
            best, cpu = wall, time.process_time() - c0
    return best, cpu, out


def _ray_lengths(rs: RaySet, dirs: np.ndarray) -> np.ndarray:
    """3D length of every ray up to the horizontal range or the slab exit, cell units (A*E,)."""
    horiz = np.hypot(dirs[:, 0], dirs[:, 1])
    with np.errstate(divide="ignore"):
        t_range = rs.range_cells / horiz
        t_slab = np.where(
            dirs[:, 2] < 0,
            rs.camera_height / -dirs[:, 2],
            np.where(dirs[:, 2] > 0, (rs.n_layers - rs.camera_height) / dirs[:, 2], np.inf),
        )
    return np.minimum(t_range, t_slab)


def _sums_from_mask(
    vis: np.ndarray, grid: ScoringGrid, iy: int, ix: int, hc: float, delta: float
) -> tuple[float, float]:
    k, y, x = np.nonzero(vis)
    d = np.maximum(np.sqrt((x - ix) ** 2 + (y - iy) ** 2 + (k + 0.5 - hc) ** 2), 1.0)
    f = grid.prob[k, y, x].astype(np.float64) / (d * grid.grid.resolution)
    low = grid.prob[k, y, x] < delta
    return float(f[low].sum()), float(f[~low].sum())


class TorchMarcher:
    """Peer 1: fixed-step sampling along each ray with plain torch ops."""

    def __init__(self, rs: RaySet, step: float = 0.5):
        self.rs = rs
        dirs = rs.directions_3d().reshape(-1, 3)
        self.dirs = torch.as_tensor(dirs)
        self.t_max = torch.as_tensor(_ray_lengths(rs, dirs))
        n = int(math.ceil(float(self.t_max.max()) / step))
        self.t = (torch.arange(n, dtype=torch.float64) + 0.5) * step

    def visible(self, grid: ScoringGrid, iy: int, ix: int) -> np.ndarray:
        nz, ny, nx = grid.state.shape
        state = torch.as_tensor(grid.state)
        cam = torch.tensor([ix + 0.5, iy + 0.5, self.rs.camera_height], dtype=torch.float64)
        pts = cam + self.t[None, :, None] * self.dirs[:, None, :]  # (R, S, 3)
        ijk = torch.floor(pts).long()
        x, y, z = ijk[..., 0], ijk[..., 1], ijk[..., 2]
        valid = (
            (self.t[None, :] <= self.t_max[:, None])
            & (z >= 0)
            & (z < nz)
            & (y >= 0)
            & (y < ny)
            & (x >= 0)
            & (x < nx)
        )
        # once a ray leaves the grid sideways it is gone
        valid = torch.cumprod(valid | (z < 0) | (z >= nz), dim=1).bool() & valid
        flat = (z.clamp(0, nz - 1) * ny + y.clamp(0, ny - 1)) * nx + x.clamp(0, nx - 1)
        occ = (state.reshape(-1)[flat] == ScoringGrid.OCCUPIED) & valid
        blocked_before = (torch.cumsum(occ.int(), dim=1) - occ.int()) > 0
        vis = valid & ~blocked_before
        out = torch.zeros(nz * ny * nx, dtype=torch.bool)
        out[flat[vis]] = True
        return out.reshape(nz, ny, nx).numpy()


class Open3DPeer:
    """Peer 2: Embree ray casting against the occupied voxels' exposed faces, then the voxels
    passed up to the hit by fixed-step sampling (numpy)."""

    def __init__(self, grid: ScoringGrid, rs: RaySet, step: float = 0.5):
        import open3d as o3d

        self.o3d = o3d
        self.rs = rs
        verts, tris = exposed_faces(grid.state)
        mesh = o3d.t.geometry.TriangleMesh()
        mesh.vertex.positions = o3d.core.Tensor(verts)
        mesh.triangle.indices = o3d.core.Tensor(tris)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(mesh)
        self.n_triangles = len(tris)
        self.dirs = rs.directions_3d().reshape(-1, 3)
        self.t_max = _ray_lengths(rs, self.dirs)
        self.step = step
        self.cast_s = 0.0

    def visible(self, grid: ScoringGrid, iy: int, ix: int) -> np.ndarray:
        nz, ny, nx = grid.state.shape
        cam = np.array([ix + 0.5, iy + 0.5, self.rs.camera_height])
        rays = np.concatenate([np.broadcast_to(cam, self.dirs.shape), self.dirs], 1)
        t0 = time.perf_counter()
        ans = self.scene.cast_rays(self.o3d.core.Tensor(rays.astype(np.float32)))
        t_hit = ans["t_hit"].numpy().astype(np.float64)
        self.cast_s += time.perf_counter() - t0
        hit = t_hit <= self.t_max
        t_end = np.where(hit, t_hit, self.t_max)
        n = int(math.ceil(t_end.max() / self.step))
        ts = (np.arange(n) + 0.5) * self.step
        pts = cam + ts[None, :, None] * self.dirs[:, None, :]
        ijk = np.floor(pts).astype(np.int64)
        x, y, z = ijk[..., 0], ijk[..., 1], ijk[..., 2]
        inside = (z >= 0) & (z < nz) & (y >= 0) & (y < ny) & (x >= 0) & (x < nx)
        keep = (ts[None, :] < t_end[:, None]) & inside
        out = np.zeros((nz, ny, nx), bool)
        out[z[keep], y[keep], x[keep]] = True
        hp = np.floor(cam + (t_hit[hit] + 1e-4)[:, None] * self.dirs[hit]).astype(np.int64)
        ok = (
            (hp[:, 2] >= 0)
            & (hp[:, 2] < nz)
            & (hp[:, 1] >= 0)
            & (hp[:, 1] < ny)
            & (hp[:, 0] >= 0)
            & (hp[:, 0] < nx)
        )
        out[hp[ok, 2], hp[ok, 1], hp[ok, 0]] = True
        return out


def _peer_sums(peer, grid: ScoringGrid, cells: np.ndarray, rs: RaySet, delta: float) -> np.ndarray:
    """(explore, exploit) of each cell from a peer's visible-voxel mask."""
    return np.array([
        _sums_from_mask(peer.visible(grid, int(y), int(x)), grid, int(y), int(x),
                        rs.camera_height, delta)
        for y, x in cells
    ])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.median(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))


def coverage_vs_line_of_sight(
    grid: ScoringGrid, scorer: PoloScorer, cells: np.ndarray, half: int = 24
) -> dict[str, float]:
    """Recall / Jaccard of our visible set against exact centre line of sight, on crops."""
    recall, jacc = [], []
    for iy, ix in cells:
        y0, x0 = max(0, iy - half), max(0, ix - half)
        sub = ScoringGrid(
            state=grid.state[:, y0 : iy + half, x0 : ix + half].copy(),
            prob=grid.prob[:, y0 : iy + half, x0 : ix + half].copy(),
            grid=GridSpec2D(0, 0, grid.grid.resolution, 2 * half, 2 * half),
        )
        s = make(
            "scorer", ["+scorer=polo"],
            range_m=(half - 1) * grid.grid.resolution,
            camera_height=scorer.camera_height,
            n_azimuth=scorer.n_azimuth,
            n_elevation=scorer.n_elevation,
        )
        rs = s.rayset(sub)
        tr = build_traces(rs)
        cy, cx = np.array([iy - y0]), np.array([ix - x0])
        vis = visible_mask(
            sub.state,
            cy,
            cx,
            tr.offsets,
            tr.n_steps,
            tr.cover,
            tr.column_cover,
            tr.layer_order,
            np.uint64(tr.full_mask),
        )[0]
        ours = set(map(tuple, np.argwhere(vis)))
        los = line_of_sight_set(sub, int(cy[0]), int(cx[0]), rs)
        recall.append(len(los & ours) / max(len(los), 1))
        jacc.append(len(los & ours) / max(len(los | ours), 1))
    return {"los_recall": float(np.mean(recall)), "los_jaccard": float(np.mean(jacc))}


def empty_slab_coverage(scorer: PoloScorer, n_layers: int = 15) -> dict[str, float]:
    """Fraction of the voxels within range that the ray set reaches when nothing blocks: the
    whole disc, and the ring 9-10 m (does the ray set still cover far voxels?)."""
    r = int(round(scorer.range_m / 0.1))
    n = 2 * r + 11
    state = np.zeros((n_layers, n, n), np.int8)
    grid = ScoringGrid(
        state=state, prob=np.zeros(state.shape, np.float32), grid=GridSpec2D(0.0, 0.0, 0.1, n, n)
    )
    rs = scorer.rayset(grid)
    tr = build_traces(rs)
    c = np.array([n // 2])
    vis = visible_mask(
        state,
        c,
        c,
        tr.offsets,
        tr.n_steps,
        tr.cover,
        tr.column_cover,
        tr.layer_order,
        np.uint64(tr.full_mask),
    )[0]
    yy, xx = np.mgrid[0:n, 0:n]
    h = np.hypot(yy - n // 2, xx - n // 2)
    disc, ring = h <= r, (h >= 0.9 * r) & (h <= r)
    return {
        "empty_coverage_disc": float(vis[:, disc].mean()),
        "empty_coverage_ring_9_10m": float(vis[:, ring].mean()),
    }


def real_map_grids(steps: tuple[int, ...], episode: int = 0) -> dict[int, ScoringGrid]:
    """The mapper's scoring grid (192 x 192 around the agent) after ``steps`` steps of an FBE
    episode with the ground-truth detector (the default Hydra config otherwise)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from polo.episode import run_episode

    overrides = ["agent=fbe", "detector=gt"]
    sim, detector, mapper, agent = (make(node, overrides)
                                    for node in ("sim", "detector", "mapper", "agent"))
    checked_distance = config_node("runner", overrides)["checked_distance"]
    ep = sim.episodes("val", episode + 1)[episode]
    out: dict[int, ScoringGrid] = {}
    for n in steps:
        run_episode(
            sim=sim, detector=detector, mapper=mapper, agent=agent, episode=ep, max_steps=n,
            checked_distance=checked_distance,
        )
        pose = sim.pose
        out[n] = mapper.scoring_grid(pose.x, pose.y, 192)
    return out


def time_real_maps(
    scorer: PoloScorer, steps: tuple[int, ...], repeats: int, dense_repeats: int, seed: int
) -> dict[str, object]:
    """Ours on real mapper grids: 150 candidates and every free column (dense), per stage."""
    out: dict[str, object] = {}
    for n, grid in real_map_grids(steps).items():
        st = grid.state
        # free columns: nothing occupied above the floor layer, the floor layer mapped
        free = (st[1:] != ScoringGrid.OCCUPIED).all(0) & (st[0] != ScoringGrid.UNKNOWN)
        cells = np.argwhere(free)
        cands = sample_candidates(free, 150, np.random.default_rng(seed))
        scorer.visibility(grid, cands[:2])
        t150, cpu150, (_, _, nu) = _timed(lambda g=grid, c=cands: scorer.visibility(g, c), repeats)
        t_dense, cpu_dense, _ = _timed(
            lambda g=grid, c=cells: scorer.visibility(g, c), dense_repeats
        )
        counts = np.bincount(st.ravel(), minlength=3) / st.size
        key = f"real_{n}steps"
        out.update(
            {
                f"{key}_unknown_frac": float(counts[0]),
                f"{key}_occupied_frac": float(counts[2]),
                f"{key}_n_candidates": int(len(cands)),
                f"{key}_n_dense": int(len(cells)),
                f"{key}_ours_150_s": t150,
                f"{key}_ours_150_cpu_s": cpu150,
                f"{key}_ours_dense_s": t_dense,
                f"{key}_ours_dense_cpu_s": cpu_dense,
                f"{key}_mean_visible_unknown_voxels": float(nu.mean()),
            }
        )
        print(
            f"real map after {n} steps (unknown {counts[0]:.0%}, occupied {counts[2]:.1%}): "
            f"ours 150 candidates {t150 * 1e3:.1f} ms (cpu {cpu150 * 1e3:.0f} ms); dense "
            f"{len(cells)} cells {t_dense:.2f} s (cpu {cpu_dense:.2f} s)"
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-real", action="store_true", help="skip the real-map timings")
    args = ap.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    repeats = 3 if args.quick else 7
    n_peer = 3 if args.quick else 8

    grid, navigable = synthetic_house_grid(args.seed)
    scorer = make("scorer", ["+scorer=polo"])
    rs = scorer.rayset(grid)
    rng = np.random.default_rng(args.seed)
    cands = sample_candidates(navigable, 150, rng)
    dense = np.argwhere(navigable)
    counts = np.bincount(grid.state.ravel(), minlength=3) / grid.state.size
    print(
        f"grid {grid.state.shape}, unknown {counts[0]:.0%} free {counts[1]:.0%} occupied "
        f"{counts[2]:.0%}; rays {rs.n_azimuth} x {rs.n_elevation}; navigable {len(dense)}"
    )

    t0 = time.perf_counter()
    scorer.visibility(grid, cands[:2])  # compile / load cache, tabulate traces
    first_call = time.perf_counter() - t0
    t150, cpu150, (ex, ei, nu) = _timed(lambda g=grid, c=cands: scorer.visibility(g, c), repeats)
    t_dense, cpu_dense, _ = _timed(lambda: scorer.visibility(grid, dense), 1 if args.quick else 2)
    print(
        f"ours (numba): 150 candidates {t150 * 1e3:.1f} ms; dense {len(dense)} cells "
        f"{t_dense:.2f} s; first call {first_call:.2f} s"
    )

    real: dict[str, object] = {}
    if not args.no_real:
        try:
            real = time_real_maps(scorer, (30, 150), repeats, 1, args.seed)
        except Exception as err:  # the simulator may be unavailable (no GL): say so, go on
            print(f"real maps skipped: {type(err).__name__}: {err}")
            real = {"real_maps_error": f"{type(err).__name__}: {err}"}

    sub = cands[:n_peer]
    torch_scorer = make("scorer", ["+scorer=polo"], backend="torch")
    t_torch_ours, _, _ = _timed(lambda: torch_scorer.visibility(grid, sub[:2]), 1)
    per_torch_ours = t_torch_ours / 2

    marcher = TorchMarcher(rs)
    marcher.visible(grid, int(sub[0, 0]), int(sub[0, 1]))  # warm up
    t0 = time.perf_counter()
    m_sums = _peer_sums(marcher, grid, sub, rs, scorer.delta)
    per_marcher = (time.perf_counter() - t0) / len(sub)

    t0 = time.perf_counter()
    peer = Open3DPeer(grid, rs)
    build_o3d = time.perf_counter() - t0
    t0 = time.perf_counter()
    o_sums = _peer_sums(peer, grid, sub, rs, scorer.delta)
    per_o3d = (time.perf_counter() - t0) / len(sub)
    cast_share = peer.cast_s / len(sub)

    ours_sub = np.stack([ex[:n_peer], ei[:n_peer]], 1)
    cov = coverage_vs_line_of_sight(grid, scorer, cands[:2])
    cov.update(empty_slab_coverage(scorer))
    n150, nd = len(cands), len(dense)
    fig = {
        "grid": list(grid.state.shape),
        "rays_per_candidate": rs.n_azimuth * rs.n_elevation,
        "range_m": scorer.range_m,
        "n_candidates": n150,
        "n_dense": nd,
        "ours_150_s": t150,
        "ours_dense_s": t_dense,
        "ours_150_cpu_s": cpu150,
        "ours_dense_cpu_s": cpu_dense,
        "ours_first_call_s": first_call,
        "ours_torch_backend_150_s_extrapolated": per_torch_ours * n150,
        "torch_marcher_150_s_extrapolated": per_marcher * n150,
        "open3d_150_s_extrapolated": per_o3d * n150,
        "open3d_cast_only_150_s_extrapolated": cast_share * n150,
        "open3d_scene_build_s": build_o3d,
        "open3d_triangles": peer.n_triangles,
        "torch_marcher_dense_s_extrapolated": per_marcher * nd,
        "open3d_dense_s_extrapolated": per_o3d * nd,
        "ratio_torch_marcher_over_ours_150": per_marcher * n150 / t150,
        "ratio_open3d_over_ours_150": per_o3d * n150 / t150,
        "ratio_open3d_cast_only_over_ours_150": cast_share * n150 / t150,
        "ratio_torch_marcher_over_ours_dense": per_marcher * nd / t_dense,
        "ratio_open3d_over_ours_dense": per_o3d * nd / t_dense,
        "peer_subset_candidates": int(len(sub)),
        "agree_torch_marcher_explore_median_rel": _rel(m_sums[:, 0], ours_sub[:, 0]),
        "agree_torch_marcher_exploit_median_rel": _rel(m_sums[:, 1], ours_sub[:, 1]),
        "agree_open3d_explore_median_rel": _rel(o_sums[:, 0], ours_sub[:, 0]),
        "agree_open3d_exploit_median_rel": _rel(o_sums[:, 1], ours_sub[:, 1]),
        "mean_visible_unknown_voxels": float(nu.mean()),
        **cov,
        **real,
        "torch_threads": torch.get_num_threads(),
        "load_avg_1min": os.getloadavg()[0],
        "cores": os.cpu_count(),
    }
    print(f"peers timed on {len(sub)} candidates and extrapolated linearly:")
    print(
        f"  torch marcher: {per_marcher * 1e3:.0f} ms/candidate -> 150: "
        f"{fig['torch_marcher_150_s_extrapolated']:.1f} s "
        f"({fig['ratio_torch_marcher_over_ours_150']:.0f}x ours), dense: "
        f"{fig['torch_marcher_dense_s_extrapolated']:.0f} s "
        f"({fig['ratio_torch_marcher_over_ours_dense']:.0f}x ours)"
    )
    print(
        f"  open3d:        {per_o3d * 1e3:.0f} ms/candidate (cast {cast_share * 1e3:.0f} ms) -> "
        f"150: {fig['open3d_150_s_extrapolated']:.1f} s "
        f"({fig['ratio_open3d_over_ours_150']:.0f}x ours; cast only "
        f"{fig['ratio_open3d_cast_only_over_ours_150']:.1f}x), dense: "
        f"{fig['open3d_dense_s_extrapolated']:.0f} s "
        f"({fig['ratio_open3d_over_ours_dense']:.0f}x ours)"
    )
    print(f"  our torch backend (CPU): {per_torch_ours * 1e3:.0f} ms/candidate")
    print(
        "agreement (median relative difference of the sums, peers vs ours): "
        f"marcher explore {fig['agree_torch_marcher_explore_median_rel']:.3f} exploit "
        f"{fig['agree_torch_marcher_exploit_median_rel']:.3f}; open3d explore "
        f"{fig['agree_open3d_explore_median_rel']:.3f} exploit "
        f"{fig['agree_open3d_exploit_median_rel']:.3f}"
    )
    print(
        "ray-set coverage vs exact centre line of sight (2.3 m crops): recall "
        f"{cov['los_recall']:.4f}, jaccard {cov['los_jaccard']:.3f} (ours also holds voxels "
        "only partly hidden); empty slab: voxels reached within 10 m "
        f"{cov['empty_coverage_disc']:.4f}, at 9-10 m {cov['empty_coverage_ring_9_10m']:.4f}"
    )
    print(json.dumps(fig))


if __name__ == "__main__":
    main()
