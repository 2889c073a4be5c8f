"""Full agent loop speed: steps per second per agent (simulator + detector + mapper + agent).

    python benchmarks/agent_loop.py [--agents fbe,polo_r,...] [--episodes 2] [--max-steps 300]
    python benchmarks/agent_loop.py --profile [--agents max_coverage] [--top 25]
    python benchmarks/agent_loop.py --max-steps 0 --episodes 10 --project   # full val episodes

``--max-steps 0`` runs whole episodes (the simulator's 1,250-step budget) and reports mean
seconds per episode; ``--project`` then projects the wall time of ``experiment=paper_table``
(every row, 200 test episodes, on ``--cores`` parallel jobs) from those figures (val episodes
stand in for test ones; the ground-truth-perception rows use their agent's figure).

Runs on one core by default (numba/torch/BLAS threads = 1), as the speed target is stated
(must >= 60 steps/s, aim >= 100; the home-robot OVMM baseline runs about 24). Prints a
per-component breakdown (ms per step) and, on the last line, one JSON object.

``polo_exact`` (exact POLo on every reachable cell, the reference POLoNet approximates) is
included for the record: its dense scoring is seconds per decision on one core, so it runs far
below the target by construction; the targets apply to the paper's agents.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")
THREADS = os.environ.get("POLO_BENCH_THREADS", "1")
for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(var, THREADS)

OVMM_BASELINE_STEPS_PER_S = 24.0  # home-robot OVMM heuristic baseline (reported figure)


def timed(obj, name, bucket):
    fn = getattr(obj, name)

    def wrapper(*a, **k):
        t = time.perf_counter()
        out = fn(*a, **k)
        bucket[name] += time.perf_counter() - t
        return out

    setattr(obj, name, wrapper)


class TimedDetector:
    """Wraps a detector and accumulates the time spent in it."""

    def __init__(self, det):
        self.det, self.seconds = det, 0.0

    def reset(self, **kw):
        self.det.reset(**kw)

    def __call__(self, obs):
        t = time.perf_counter()
        r = self.det(obs)
        self.seconds += time.perf_counter() - t
        return r


def profile_rows(prof, steps: int, top: int) -> list[dict]:
    """The ``top`` functions by own time: calls per step, own and cumulative ms per step, share."""
    st = pstats.Stats(prof)
    total = sum(v[2] for v in st.stats.values()) or 1.0
    rows = []
    for (file, line, func), (_cc, nc, tt, ct, _callers) in sorted(
            st.stats.items(), key=lambda kv: -kv[1][2])[:top]:
        where = f"{Path(file).name}:{line}" if line else file
        rows.append({"function": f"{func} ({where})", "calls_per_step": round(nc / steps, 2),
                     "own_ms_per_step": round(1000 * tt / steps, 3),
                     "cum_ms_per_step": round(1000 * ct / steps, 3),
                     "own_share": round(tt / total, 3)})
    print(f"  {'own %':>6} {'own ms':>7} {'cum ms':>7} {'calls':>7}  function (per step)")
    for r in rows:
        print(f"  {100 * r['own_share']:6.1f} {r['own_ms_per_step']:7.3f} "
              f"{r['cum_ms_per_step']:7.3f} {r['calls_per_step']:7.2f}  {r['function']}")
    return rows


def paper_rows() -> dict[str, str]:
    """Row name -> agent of ``experiment=paper_table`` (from its sweep list and conf/row/)."""
    import yaml

    exp = yaml.safe_load((ROOT / "conf/experiment/paper_table.yaml").read_text())
    rows = str(exp["hydra"]["sweeper"]["params"]["+row"]).split(",")
    out = {}
    for row in rows:
        spec = yaml.safe_load((ROOT / "conf/row" / f"{row.strip()}.yaml").read_text())
        agent = next(str(d["override /agent"]) for d in spec["defaults"]
                     if isinstance(d, dict) and "override /agent" in d)
        out[row.strip()] = agent
    return out


def project_table(agents: dict, episodes: int, cores: int) -> dict:
    """Wall time of every paper-table row at ``episodes`` episodes from the measured seconds per
    whole episode; the rows spread over ``cores`` parallel jobs (greedy, slowest first)."""
    rows, missing = {}, []
    for row, agent in paper_rows().items():
        a = agents.get(agent)
        if a is None or not a.get("whole_episodes"):
            missing.append(row)
            continue
        rows[row] = episodes * a["s_per_episode"]
    loads = [0.0] * max(1, cores)
    for sec in sorted(rows.values(), reverse=True):
        loads[loads.index(min(loads))] += sec
    total = sum(rows.values())
    without_exact = sum(v for k, v in rows.items() if k != "polo_exact")
    res = {"rows_h": {k: round(v / 3600, 2) for k, v in rows.items()},
           "core_hours": round(total / 3600, 2), "wall_h_on_cores": round(max(loads) / 3600, 2),
           "wall_h_without_polo_exact": round(without_exact / 3600 / max(1, cores), 2),
           "cores": cores, "episodes_per_row": episodes, "not_measured": missing}
    print(f"projected experiment=paper_table at {episodes} episodes/row on {cores} cores: "
          f"{res['wall_h_on_cores']:.1f} h ({res['core_hours']:.1f} core-h; without POLo exact "
          f"~{res['wall_h_without_polo_exact']:.1f} h); not measured: {missing or 'none'}")
    return res


def build(agent: str, detector: str, tmp: str):
    from hydra.utils import instantiate

    from polo.testing import compose_config

    cfg = compose_config([f"agent={agent}", f"detector={detector}"], tmp)
    return (instantiate(cfg.sim), instantiate(cfg.detector), instantiate(cfg.mapper),
            instantiate(cfg.agent))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--agents",
                    default="random,fbe,max_prob,max_coverage,polo_2d,polo_r,polonet,polo_exact")
    ap.add_argument("--detector", default="detic_like")
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--max-steps", type=int, default=300,
                    help="step cap per episode (0: the simulator's own budget, whole episodes)")
    ap.add_argument("--project", action="store_true",
                    help="project the paper table's wall time from the measured s/episode")
    ap.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                    help="parallel jobs for --project")
    ap.add_argument("--table-episodes", type=int, default=200)
    ap.add_argument("--profile", action="store_true",
                    help="cProfile the timed episodes of each agent and print the top functions")
    ap.add_argument("--top", type=int, default=25, help="functions listed per agent (--profile)")
    args = ap.parse_args()

    import tempfile

    import torch

    torch.set_num_threads(int(THREADS))
    from polo.episode import run_episode
    from polo.testing import config_node

    checked_distance = config_node("runner")["checked_distance"]

    out: dict = {"benchmark": "agent_loop", "threads": int(THREADS), "cores": os.cpu_count(),
                 "episodes": args.episodes, "max_steps": args.max_steps,
                 "ovmm_baseline_steps_per_s": OVMM_BASELINE_STEPS_PER_S, "agents": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.agents.split(","):
            sim, det, mapper, agent = build(name, args.detector, tmp)
            eps = sim.episodes("val", args.episodes + 1)
            # warm-up episode: numba caches, house compile, first GL context
            run_episode(sim=sim, detector=det, mapper=mapper, agent=agent, episode=eps[-1],
                        max_steps=20, checked_distance=checked_distance)
            bucket: dict = defaultdict(float)
            timed(sim, "step", bucket)
            timed(mapper, "update", bucket)
            timed(agent, "act", bucket)
            timed_det = TimedDetector(det)

            steps = 0
            loop = 0.0
            wall = 0.0
            prof = cProfile.Profile() if args.profile else None
            for ep in eps[: args.episodes]:
                if prof is not None:
                    prof.enable()
                res = run_episode(sim=sim, detector=timed_det, mapper=mapper, agent=agent,
                                  episode=ep, max_steps=args.max_steps or None,
                                  checked_distance=checked_distance)
                wall += res["wall_time_s"]
                if prof is not None:
                    prof.disable()
                steps += res["steps"]
                loop += res["steps"] / res["steps_per_s"]
            if prof is not None:
                print(f"{name}: profile of {steps} steps (own time, top {args.top})")
                out.setdefault("profile", {})[name] = profile_rows(prof, steps, args.top)
            bucket["detector"] = timed_det.seconds
            per = {k: round(1000 * v / max(steps, 1), 3) for k, v in bucket.items()}
            other = 1000 * loop / max(steps, 1) - sum(per.values())
            per["other_incl_coverage_metrics"] = round(other, 3)
            sps = steps / loop if loop > 0 else float("nan")
            out["agents"][name] = {
                "steps": steps,
                "steps_per_s": round(sps, 1),
                "ratio_vs_ovmm_baseline": round(sps / OVMM_BASELINE_STEPS_PER_S, 2),
                "ms_per_step": per,
                "s_per_episode": round(wall / max(args.episodes, 1), 2),
                "whole_episodes": not args.max_steps,
            }
            print(f"{name:>14}: {sps:6.1f} steps/s  ({per})", flush=True)
    if args.project:
        out["projection"] = project_table(out["agents"], args.table_episodes, args.cores)
    try:
        out["load_avg_1min"] = round(os.getloadavg()[0], 2)
    except OSError:
        pass
    print(json.dumps(out))


if __name__ == "__main__":
    main()
