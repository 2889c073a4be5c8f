"""Recording overhead of ``recorder=rerun`` at its default settings, and recording size.

Two measurements, both printed in the final JSON line:

* ``real``: the real episode loop (``polo.episode.run_episode`` with the configured simulator,
  detector and voxel mapper) for each agent of ``--agents`` (default: ``fbe``, a map-based agent
  that plans, and ``random``, a map-updating random agent: the cheapest loop, the worst case for
  the ratio), run with and without the recorder on the same episode, alternating, ``--reps``
  times; the fastest run of each counts. Overhead = extra episode time / episode time without
  it, in wall time and in process CPU time (all threads, rerun's own included; steadier than
  wall time on a shared machine). An agent whose components cannot be built here is skipped.
* ``synthetic``: the recorder alone on a synthetic episode (120x160 depth, detector images,
  20k voxels every 10 steps, a 192x192 score map every 10 steps), as ms per step; related to the
  design's loop budget (40 steps/s = 25 ms per step).

File sizes are scaled to 1000 steps.
Usage: ``python benchmarks/recording.py [--steps 300] [--reps 3] [--agents fbe,random]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from polo.testing import config_node, make

LOOP_BUDGET_S = 1.0 / 40.0  # full agent loop >= 40 steps/s


def _synthetic(steps: int, reps: int, out: Path) -> dict:
    from polo.testing.episode import (
        synthetic_house,
        synthetic_spec,
        synthetic_steps,
        synthetic_truth,
    )

    house = synthetic_house()
    truth, spec = synthetic_truth(house), synthetic_spec(house)
    items = list(synthetic_steps(house, steps, n_voxels=20_000))
    walls, cpus, size = [], [], 0
    for rep in range(reps):
        rec = make("recorder", ["recorder=rerun"], output_dir=str(out / f"syn{rep}"))
        t0, c0 = time.perf_counter(), time.process_time()
        rec.start_episode(spec, house, truth)
        for item in items:
            rec.log_step(*item)
        path = rec.end_episode({"episode_id": spec.episode_id, "steps": steps})
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)  # all threads of the process (rerun's too)
        size = os.path.getsize(path)
    per_step = min(walls) / steps
    return {
        "steps": steps,
        "ms_per_step": round(per_step * 1e3, 3),
        "cpu_ms_per_step": round(min(cpus) / steps * 1e3, 3),
        "median_ms_per_step": round(statistics.median(walls) / steps * 1e3, 3),
        "overhead_vs_loop_budget": round(per_step / LOOP_BUDGET_S, 4),
        "mb_per_1000_steps": round(size / 1e6 * 1000 / steps, 2),
    }


def _components(agent: str):
    """sim, detector, mapper, agent from the real config (``agent=<name>``); for ``random`` a
    random agent that still updates the map (so voxels are recorded)."""
    built = [make(k, [f"agent={agent}"]) for k in ("sim", "detector", "mapper", "agent")]
    if agent == "random":
        built[3].uses_maps = True
        built[3].stop_probability = 0.0
    return built


def _real(agent_name: str, steps: int, reps: int, out: Path) -> dict:
    from polo.episode import run_episode

    try:
        sim, detector, mapper, agent = _components(agent_name)
        episode = sim.episodes("val", 1)[0]
    except Exception as exc:  # noqa: BLE001 - report why instead of failing the benchmark
        return {"skipped": f"{type(exc).__name__}: {exc}"}

    checked_distance = config_node("runner")["checked_distance"]

    def once(recorder) -> tuple[float, float, dict]:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_episode(sim=sim, detector=detector, mapper=mapper, agent=agent,
                          episode=episode, recorder=recorder, max_steps=steps,
                          checked_distance=checked_distance)
        return time.perf_counter() - t0, time.process_time() - c0, res

    once(None)  # warm-up: numba compilation, caches
    runs: dict[str, list] = {"without": [], "with": []}
    size, n = 0, steps
    for rep in range(reps):  # alternate, so slow phases of a busy machine hit both
        runs["without"].append(once(None)[:2])
        wall, cpu, res = once(make("recorder", ["recorder=rerun"],
                                   output_dir=str(out / f"{agent_name}{rep}")))
        runs["with"].append((wall, cpu))
        size, n = os.path.getsize(res["recording"]), res["steps"]
    (bw, bc), (rw, rc) = ([min(v[i] for v in runs[k]) for i in (0, 1)]
                          for k in ("without", "with"))
    return {
        "agent": agent_name,
        "backend": getattr(sim, "backend", "?"),
        "steps": n,
        "ms_per_step_without": round(bw / n * 1e3, 3),
        "ms_per_step_with": round(rw / n * 1e3, 3),
        "overhead": round((rw - bw) / bw, 4),
        "cpu_ms_per_step_without": round(bc / n * 1e3, 3),
        "cpu_ms_per_step_with": round(rc / n * 1e3, 3),
        "cpu_overhead": round((rc - bc) / bc, 4),
        "mb_per_1000_steps": round(size / 1e6 * 1000 / n, 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--agents", default="fbe,random",
                    help="agents of the real loop (config names; 'random' = map-updating random "
                         "agent, the cheapest loop, so the worst case); '' = synthetic only")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        syn = _synthetic(args.steps, args.reps, out)
        print("synthetic:", syn, file=sys.stderr)
        real = {}
        for name in filter(None, args.agents.split(",")):
            real[name] = _real(name, args.steps, args.reps, out)
            print(f"real {name}:", real[name], file=sys.stderr)
    first = next((r for r in real.values() if "cpu_overhead" in r), None)
    figures = {
        "benchmark": "recording",
        "target_overhead": 0.15,
        # headline: CPU-time overhead in the first real loop (wall time on a shared, loaded
        # machine is noisier); the synthetic figure relates ms/step to the 25 ms loop budget
        "overhead": first["cpu_overhead"] if first else syn["overhead_vs_loop_budget"],
        "synthetic": syn,
        "real": real,
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "cores": os.cpu_count(),
    }
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
