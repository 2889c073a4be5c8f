"""Mapping update time for one 120x160 depth frame vs OctoMap.

A closed 7 m x 7 m room (walls, floor, table, counter, couch, boxes) is ray cast analytically
(``polo.testing.scenes``) along a short trajectory. For each frame, in the same process and
single-threaded (OMP_NUM_THREADS=1, numba kernels are serial):

* ``Voxel3DMapper.update`` (occupancy carving + eq. 2 probability update with a detection), with
  the default coarse-to-fine carving and with exact carving (``carve_levels=0``);
* ``octomap.OcTree(0.05).insertPointCloud`` with the same world points, origin and max range.

Agreement: on a random sample of voxels our map knows, the fraction OctoMap classifies the same
(free / occupied), among those OctoMap knows too. Last line: one JSON object.

    python benchmarks/mapping.py [--frames 30]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from polo.geometry import camera_position, depth_to_points  # noqa: E402
from polo.mapping import Voxel3DMapper  # noqa: E402
from polo.perception import GroundTruthDetector  # noqa: E402
from polo.testing import camera, make  # noqa: E402
from polo.testing.scenes import room_scene  # noqa: E402
from polo.types import Pose, ScoringGrid  # noqa: E402


def trajectory(n: int) -> list[Pose]:
    poses = []
    for k in range(n):
        a = 2 * math.pi * k / n
        poses.append(Pose(-1.2 + 1.0 * math.cos(a), -0.8 + 1.0 * math.sin(a), a * 2.0 + 0.3))
    return poses


CPU: dict[int, list[float]] = {}  # thread CPU time per frame of the last run, by mapper


def run_ours(mapper, obss, dets, start) -> list[float]:
    mapper.reset(start, obss[0][1], None)
    ts, cpu = [], []
    for (obs, _), det in zip(obss, dets, strict=True):
        t, c = time.perf_counter(), time.thread_time()
        mapper.update(obs, det)
        ts.append(time.perf_counter() - t)
        cpu.append(time.thread_time() - c)
    CPU[id(mapper)] = cpu
    return ts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--samples", type=int, default=20000)
    args = ap.parse_args()
    import octomap

    cam = camera()
    scene = room_scene(size=7.0)
    poses = trajectory(args.frames)
    start = Pose(0.0, 0.0, 0.0)  # grid lattice = OctoMap's lattice (multiples of 5 cm)
    obss = [(scene.render(p, cam, step=k), cam) for k, p in enumerate(poses)]
    det = GroundTruthDetector()
    cats = {
        0: "floor",
        1: "wall",
        2: "wall",
        3: "wall",
        4: "wall",
        10: "table",
        11: "counter",
        12: "couch",
        30: "cup",
    }
    det.reset(
        goal_category="cup",
        receptacle_category="table",
        instance_categories=cats,
        camera=cam,
        seed=0,
    )
    dets = [det(o) for o, _ in obss]
    finite = np.mean([np.isfinite(o.depth).mean() for o, _ in obss])

    ours = make("mapper")
    exact = make("mapper", carve_levels=0)
    # warm-up (numba compile / cache load, page faults of a first map)
    run_ours(ours, obss[:3], dets[:3], start)
    run_ours(exact, obss[:3], dets[:3], start)
    t_ours = run_ours(ours, obss, dets, start)
    c_ours = CPU[id(ours)]
    t_exact = run_ours(exact, obss, dets, start)
    c_exact = CPU[id(exact)]
    # second pass over the same frames on the filled map (steady state, no first-touch faults)
    t_ours_steady = []
    for (obs, _), d in zip(obss, dets, strict=True):
        t = time.perf_counter()
        ours.update(obs, d)
        t_ours_steady.append(time.perf_counter() - t)
    run_ours(ours, obss, dets, start)  # leave `ours` holding exactly one pass
    steps_last = int(ours.last_steps)
    steps_last_exact = int(exact.last_steps)

    tree = octomap.OcTree(0.05)
    t_oct, c_oct = [], []
    for obs, _ in obss:
        pts = depth_to_points(obs.depth, obs.pose, cam).reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(axis=1)].astype(np.float64)
        pts[:, 2] = np.maximum(pts[:, 2], 0.0)  # same floor tolerance as ours
        origin = camera_position(obs.pose, cam).astype(np.float64)
        t, c = time.perf_counter(), time.thread_time()
        tree.insertPointCloud(pts, origin, maxrange=float(cam.max_depth))
        t_oct.append(time.perf_counter() - t)
        c_oct.append(time.thread_time() - c)

    # agreement on a sample of voxels our maps know
    def agreement(m: Voxel3DMapper) -> dict:
        st = m.state()
        known = np.argwhere(st != ScoringGrid.UNKNOWN)
        rng = np.random.default_rng(0)
        pick = known[rng.choice(len(known), size=min(args.samples, len(known)), replace=False)]
        xyz = m.grid3d.voxel_centres(pick[:, 0], pick[:, 1], pick[:, 2])
        same = both = 0
        for (iz, iy, ix), p in zip(pick, xyz, strict=True):
            node = tree.search(p)
            try:
                occ = tree.isNodeOccupied(node)
            except Exception:  # octomap.NullPointerException: OctoMap does not know it
                continue
            both += 1
            same += int(occ == (st[iz, iy, ix] == ScoringGrid.OCCUPIED))
        return {
            "agreement": same / max(both, 1),
            "octomap_knows_fraction": both / max(len(pick), 1),
            "known_voxels": int(len(known)),
        }

    ag_ours = agreement(ours)
    ag_exact = agreement(exact)
    t_reset = []
    for _ in range(5):
        t = time.perf_counter()
        ours.reset(start, cam, None)
        t_reset.append(time.perf_counter() - t)

    med = float(np.median(t_ours))
    med_exact = float(np.median(t_exact))
    med_oct = float(np.median(t_oct))
    print(f"frames: {args.frames}, 120x160, finite depth {finite:.2%}")
    print(
        f"ours (coarse-to-fine carving): {med * 1e3:.2f} ms/frame "
        f"(steady {np.median(t_ours_steady) * 1e3:.2f} ms)"
    )
    print(f"ours (exact carving):          {med_exact * 1e3:.2f} ms/frame")
    print(f"octomap insertPointCloud:      {med_oct * 1e3:.2f} ms/frame")
    print(
        f"thread CPU time: ours {np.median(c_ours) * 1e3:.2f} ms, exact "
        f"{np.median(c_exact) * 1e3:.2f} ms, octomap {np.median(c_oct) * 1e3:.2f} ms"
    )
    print(f"speed-up vs octomap: {med_oct / med:.1f}x (exact {med_oct / med_exact:.1f}x)")
    print(f"agreement with octomap: {ag_ours['agreement']:.4f} (exact {ag_exact['agreement']:.4f})")
    result = {
        "benchmark": "mapping",
        "frames": args.frames,
        "image": [cam.height, cam.width],
        "update_s": med,
        "update_steady_s": float(np.median(t_ours_steady)),
        "update_p90_s": float(np.percentile(t_ours, 90)),
        "update_exact_s": med_exact,
        "octomap_insert_s": med_oct,
        # thread CPU time: robust to other processes sharing the cores
        "update_cpu_s": float(np.median(c_ours)),
        "update_exact_cpu_s": float(np.median(c_exact)),
        "octomap_insert_cpu_s": float(np.median(c_oct)),
        "speedup_vs_octomap_cpu": float(np.median(c_oct) / np.median(c_ours)),
        "load_avg_1min": os.getloadavg()[0],
        "speedup_vs_octomap": med_oct / med,
        "speedup_exact_vs_octomap": med_oct / med_exact,
        "agreement": ag_ours["agreement"],
        "agreement_exact": ag_exact["agreement"],
        "octomap_knows_fraction": ag_ours["octomap_knows_fraction"],
        "known_voxels": ag_ours["known_voxels"],
        "known_voxels_exact": ag_exact["known_voxels"],
        "reset_s": float(np.median(t_reset)),
        "voxel_steps_last_frame": steps_last,
        "voxel_steps_last_frame_exact": steps_last_exact,
        "cores": os.cpu_count(),
        "threads": 1,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
