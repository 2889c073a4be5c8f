"""Simulator benchmark: steps/s for a 120x160 depth + id frame (egl and
raycast), house generation + compile time, test-split statistics, random-agent success rate.

Usage: ``python benchmarks/sim.py [--random-episodes N]``. Last line: one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

import numpy as np

from polo.errors import PoloError
from polo.sim.house import generate_house
from polo.sim.mujoco_sim import MujocoHouseSim
from polo.sim.world import compile_house
from polo.testing import make_sim
from polo.types import Action, Kind


def steps_per_second(sim: MujocoHouseSim, episode, n: int) -> float:
    sim.reset(episode)
    rng = np.random.default_rng(0)
    actions = rng.choice([1, 1, 2, 3], n)
    t = time.perf_counter()
    for a in actions:
        sim.step(Action(int(a)))
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--random-episodes", type=int, default=20)
    args = ap.parse_args()
    out: dict = {"cores": os.cpu_count()}

    # house generation + compile, 10 rooms (the other parameters as conf/sim/mujoco_house.yaml)
    sim = make_sim(backend="raycast", raycast_threads=1)
    params = dataclasses.replace(sim.house_params, min_rooms=10, max_rooms=10)
    times_gen, times_all = [], []
    for s in range(5):
        t0 = time.perf_counter()
        h = generate_house(1000 + s, params)
        t1 = time.perf_counter()
        compile_house(h)
        t2 = time.perf_counter()
        times_gen.append(t1 - t0)
        times_all.append(t2 - t0)
    out["house_generate_s"] = float(np.median(times_gen))
    out["house_generate_compile_s"] = float(np.median(times_all))
    out["house_10room_geoms"] = int(compile_house(h).model.ngeom)
    print(
        f"10-room house: generate {out['house_generate_s'] * 1e3:.1f} ms, generate + compile "
        f"{out['house_generate_compile_s'] * 1e3:.1f} ms ({out['house_10room_geoms']} geoms)"
    )

    # test split statistics
    t0 = time.perf_counter()
    eps = sim.episodes("test")
    out["test_split_s"] = time.perf_counter() - t0
    houses = [sim.house_for_seed(s) for s in sorted({e.house_seed for e in eps})]
    rooms = [len(h.rooms) for h in houses]
    area = [h.floor_area for h in houses]
    recp = [sum(i.kind == Kind.RECEPTACLE for i in h.instances.values()) for h in houses]
    objs = [i for h in houses for i in h.instances.values() if i.kind == Kind.OBJECT]
    sizes = [max(np.subtract(o.aabb_max, o.aabb_min)) for o in objs]
    geo = np.array([e.shortest_path for e in eps])
    out.update(
        test_episodes=len(eps),
        test_houses=len(houses),
        rooms_min=min(rooms),
        rooms_max=max(rooms),
        floor_area_min=min(area),
        floor_area_max=max(area),
        floor_area_mean=float(np.mean(area)),
        receptacles_min=min(recp),
        receptacles_mean=float(np.mean(recp)),
        objects_per_house=len(objs) / len(houses),
        object_size_min=float(min(sizes)),
        object_size_max=float(max(sizes)),
        start_geodesic_mean=float(geo.mean()),
        start_geodesic_min=float(geo.min()),
        goal_pairs=len({(e.goal_category, e.receptacle_category) for e in eps}),
    )
    print(
        f"test split: {len(eps)} episodes / {len(houses)} houses in {out['test_split_s']:.1f} s;"
        f" rooms {min(rooms)}-{max(rooms)}, floor {min(area):.0f}-{max(area):.0f} m2, "
        f"receptacles >= {min(recp)} (mean {np.mean(recp):.1f}), objects "
        f"{min(sizes) * 100:.1f}-{max(sizes) * 100:.1f} cm, start geodesic mean "
        f"{geo.mean():.2f} m (min {geo.min():.2f})"
    )

    # steps/s
    ep = eps[0]
    for name, kw in (
        ("egl", dict(backend="egl")),
        ("raycast_1thread", dict(backend="raycast", raycast_threads=1)),
        ("raycast_2threads", dict(backend="raycast", raycast_threads=2)),
    ):
        try:
            s = make_sim(**kw)
            n = args.steps if name == "egl" else max(50, args.steps // 4)
            out[f"steps_per_s_{name}"] = steps_per_second(s, ep, n)
            s.close()
            print(f"steps/s {name}: {out[f'steps_per_s_{name}']:.0f}")
        except PoloError as exc:
            print(f"steps/s {name}: unavailable ({exc})")
            out[f"steps_per_s_{name}"] = None

    # uniformly random agent (STOP is one of the four actions)
    try:
        rs = make_sim(backend="egl")
        rs.reset(eps[0])
    except PoloError:
        rs = make_sim(backend="raycast")
    rng = np.random.default_rng(1)
    succ, lengths = 0, []
    for e in eps[: args.random_episodes]:
        rs.reset(e)
        while not rs.done:
            a = Action(int(rng.integers(4)))
            rs.step(a)
        succ += rs.in_success_region()
        lengths.append(rs.steps)
    out["random_agent_episodes"] = len(lengths)
    out["random_agent_success"] = succ / max(1, len(lengths))
    out["random_agent_mean_steps"] = float(np.mean(lengths))
    print(
        f"random agent: success {out['random_agent_success']:.2f} over {len(lengths)} "
        f"episodes (mean {np.mean(lengths):.1f} steps)"
    )
    print(json.dumps({k: (round(v, 5) if isinstance(v, float) else v) for k, v in out.items()}))


if __name__ == "__main__":
    main()
