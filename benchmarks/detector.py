"""Detection rate vs distance per goal category for ``detector=detic_like``.

An object of the category's typical size stands on a 0.75 m table; the camera (default
CameraSpec, 120x160 simulated, 480x640 real) looks at it from a horizontal distance d with a
small random yaw offset. Each trial is a fresh episode seed (new per-instance latents), one
frame. Prints a table and, on the last line, one JSON object.

    python benchmarks/detector.py [--trials 60]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

from polo.perception.detector import DeticLikeDetector
from polo.testing import camera as default_camera
from polo.testing import make
from polo.testing.scenes import BoxScene
from polo.types import CameraSpec, Pose

# typical sizes (x, y, z) in metres
SIZES = {
    "cup": (0.09, 0.09, 0.10),
    "apple": (0.08, 0.08, 0.08),
    "cellphone": (0.07, 0.15, 0.01),
    "bowl": (0.15, 0.15, 0.07),
    "bottle": (0.07, 0.07, 0.25),
    "book": (0.15, 0.22, 0.03),
    "teapot": (0.20, 0.15, 0.15),
}
DISTANCES = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0)


def rates(trials: int, detector: DeticLikeDetector, camera: CameraSpec) -> dict:
    out = {}
    for cat, (sx, sy, sz) in SIZES.items():
        scene = BoxScene()
        scene.add((-0.5, -0.4, 0.0), (0.5, 0.4, 0.75), 1)  # table
        scene.add((-sx / 2, -sy / 2, 0.75), (sx / 2, sy / 2, 0.75 + sz), 2)
        cats = {0: "floor", 1: "table", 2: cat}
        row = {}
        rng = np.random.default_rng(0)
        for d in DISTANCES:
            hits, pix = 0, 0
            for t in range(trials):
                a = rng.uniform(-math.pi, math.pi)
                yaw = a + math.pi + rng.uniform(-0.15, 0.15)
                pose = Pose(d * math.cos(a), d * math.sin(a), yaw)
                obs = scene.render(pose, camera, step=0)
                detector.reset(
                    goal_category=cat,
                    receptacle_category="table",
                    instance_categories=cats,
                    camera=camera,
                    seed=1000 * t + int(d * 10),
                )
                det = detector(obs)
                on = obs.instance_ids == 2
                pix += int(on.sum())
                hits += int((det.s_goal[on] > 0).any())
            row[f"{d:g}"] = {"rate": hits / trials, "sim_pixels": pix / trials}
        out[cat] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=60)
    args = ap.parse_args()
    camera = default_camera()
    det = make("detector", false_positive_rate=0.0, recp_false_positive_rate=0.0)
    t0 = time.perf_counter()
    table = rates(args.trials, det, camera)
    wall = time.perf_counter() - t0
    print(
        "detection rate vs horizontal distance (m); object on a 0.75 m table, 120x160 (ref 480x640)"
    )
    print(f"{'category':10s} " + " ".join(f"{d:>6g}" for d in DISTANCES))
    for cat, row in table.items():
        print(f"{cat:10s} " + " ".join(f"{row[f'{d:g}']['rate']:6.2f}" for d in DISTANCES))
    print(
        f"{'cup px':10s} "
        + " ".join(f"{table['cup'][f'{d:g}']['sim_pixels']:6.1f}" for d in DISTANCES)
    )
    # time of one detector call on a frame with the object in view
    scene = BoxScene().add((-0.5, -0.4, 0.0), (0.5, 0.4, 0.75), 1)
    scene.add((-0.045, -0.045, 0.75), (0.045, 0.045, 0.85), 2)
    obs = scene.render(Pose(1.5, 0.0, math.pi), camera)
    det.reset(
        goal_category="cup",
        receptacle_category="table",
        instance_categories={0: "floor", 1: "table", 2: "cup"},
        camera=camera,
        seed=1,
    )
    ts = []
    for _ in range(50):
        t = time.perf_counter()
        det(obs)
        ts.append(time.perf_counter() - t)
    result = {
        "benchmark": "detector",
        "trials": args.trials,
        "distances_m": list(DISTANCES),
        "rate": {c: [r[f"{d:g}"]["rate"] for d in DISTANCES] for c, r in table.items()},
        "cup_sim_pixels": [table["cup"][f"{d:g}"]["sim_pixels"] for d in DISTANCES],
        "detector_call_s": float(np.median(ts)),
        "wall_s": wall,
        "cores": os.cpu_count(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
