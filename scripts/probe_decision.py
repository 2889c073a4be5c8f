"""Replay one episode to a step and compare the scores of its map state: the agent's own scorer,
exact POLo, and exact POLo over the camera's elevations only, on the same candidate cells.

    python scripts/probe_decision.py val_h20000_e007 --step 450 agent=polonet
    python scripts/probe_decision.py val_h20001_e000 --step 300 agent=polo_r detector=gt

Prints, for each scorer, the cell its score picks (path cost, exploration and exploitation sums)
and the median sums of the near (< 1.5 m) and far (> 5 m) candidates, then the share of unknown
voxels per layer within 1.5 m of the robot. Hydra overrides after the options choose the agent,
detector, ... (the defaults of ``python run.py``); the episode must be one of its split's first
``--episodes``.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv: list[str] | None = None) -> int:
    import numpy as np
    from hydra.utils import instantiate

    from polo.episode import run_episode
    from polo.errors import PoloError
    from polo.planning.follower import sample_field
    from polo.testing import compose_config, make
    from polo.types import Pose

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("episode_id")
    ap.add_argument("--step", type=int, default=300, help="replay this many steps (default 300)")
    ap.add_argument("--episodes", type=int, default=200, help="search the first N of the split")
    ap.add_argument("--candidates", type=int, default=400, help="candidate cells sampled")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides (agent=..., detector=...)")
    args = ap.parse_intermixed_args(argv)
    split = args.episode_id.split("_")[0]
    try:
        cfg = compose_config([f"runner.split={split}", *args.overrides])
        sim = instantiate(cfg.sim)
        eps = [e for e in sim.episodes(split, args.episodes) if e.episode_id == args.episode_id]
        if not eps:
            raise PoloError(f"{args.episode_id} is not among the first {args.episodes} "
                            f"{split} episodes")
        det, mapper, ag = (instantiate(cfg.detector), instantiate(cfg.mapper),
                           instantiate(cfg.agent))
        if getattr(ag, "scorer", None) is None:
            raise PoloError(f"agent={cfg.agent.name} has no scorer to probe")
        r = run_episode(sim=sim, detector=det, mapper=mapper, agent=ag, episode=eps[0],
                        max_steps=args.step, checked_distance=cfg.runner.checked_distance)
    except PoloError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    x, y, yaw = r["final_pose"]
    pose = Pose(x, y, yaw)
    print(f"{args.episode_id} at step {r['steps']}: pose ({x:.2f}, {y:.2f}), explored "
          f"{r['explored_area']:.1f} m², walked {r['path_length']:.1f} m, outcome so far "
          f"{r['outcome']}")
    grid = mapper.scoring_grid(x, y, ag.grid_size)
    g = grid.grid
    pmap = ag._planning_map(mapper, pose)
    field = ag.planner.distance_field(pmap, ag._robot_cell(pmap, pose))
    iy, ix = np.mgrid[: g.ny, : g.nx]
    cx, cy = g.cell_to_world(iy, ix)
    cost = sample_field(field, pmap.grid, cx, cy)
    explored, eg = mapper.explored_2d()
    ey, ex = eg.world_to_cell(cx, cy)
    inside = eg.contains(ey, ex)
    seen = np.zeros_like(inside)
    seen[inside] = explored[ey[inside], ex[inside]]
    cand = np.argwhere(np.isfinite(cost) & seen)
    rng = np.random.default_rng(0)
    cand = cand[rng.choice(len(cand), min(args.candidates, len(cand)), replace=False)]
    d = cost[cand[:, 0], cand[:, 1]]
    scorers = {f"agent ({cfg.agent.name})": ag.scorer,
               "exact POLo": make("scorer", ["+scorer=polo"]),
               "exact, camera elevations": make("scorer", ["+scorer=polo"],
                                                elevation_deg=[-57.1, -2.9])}
    near, far = d < 1.5, d > 5.0
    for name, sc in scorers.items():
        e, xp = sc.sums(grid, cand)
        s = (e + ag.beta * xp) * np.exp(-ag.lambda_ * d)
        k = int(np.argmax(s))

        def med(v, m):
            return f"{np.median(v[m]):.1f}" if m.any() else "-"

        print(f"{name:>26}: picks d={d[k]:.2f} m (explore {e[k]:.1f}, exploit {xp[k]:.2f}); "
              f"near < 1.5 m: explore {med(e, near)}, exploit {med(xp, near)}; far > 5 m: "
              f"explore {med(e, far)}, exploit {med(xp, far)}")
    st = grid.state
    ring = np.hypot(cx - x, cy - y) < 1.5
    print("unknown share by layer within 1.5 m (bottom to top):",
          " ".join(f"{float((st[z][ring] == 0).mean()):.2f}" for z in range(st.shape[0])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
