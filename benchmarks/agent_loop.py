"""Full agent loop speed: steps per second per agent (simulator + detector + mapper + agent).

    python benchmarks/agent_loop.py [--agents fbe,polo_r,...] [--episodes 2] [--max-steps 300]
    python benchmarks/agent_loop.py --profile [--agents max_coverage] [--top 25]
    python benchmarks/agent_loop.py --agents polo_r \
        --peer 'agent.scorer.elevation_deg=[-57.1,-2.9]'   # also with these, same process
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

Before / after in one sitting:

    python benchmarks/agent_loop.py --baseline HEAD~3 --agents fbe,max_coverage,polo_r

checks the baseline commit out beside this tree (a detached ``git worktree`` under the system
temp dir), runs this same measurement script once against each tree per agent, alternating
which goes first, and prints both tables side by side with the ratios. It also compares every
episode's outcome (success, SPL, E/D, CP/D, steps, final pose): a speed change that is meant to
be exact must report every episode identical.

Every figure is measured twice: wall time and the process CPU time (all threads, so the
software-GL renderer's threads count). On a busy machine the wall figures include time spent
waiting for a core; the CPU figures do not, so they are the ones to compare against the
targets when the 1-minute load average exceeds the core count (the JSON records it).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

# the tree whose code is measured: this repository, or (in the child runs of --baseline) the
# baseline checkout, whose polo package is then imported ahead of the installed one
ROOT = Path(os.environ.get("POLO_BENCH_TREE") or Path(__file__).resolve().parents[1])
if os.environ.get("POLO_BENCH_TREE"):
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")
THREADS = os.environ.get("POLO_BENCH_THREADS", "1")
for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(var, THREADS)

OVMM_BASELINE_STEPS_PER_S = 24.0  # home-robot OVMM heuristic baseline (reported figure)


def timed(obj, name, bucket, cpu=None):
    """Wrap ``obj.name`` to add its wall time to ``bucket[name]`` and, with ``cpu``, the calling
    thread's CPU time to ``cpu[name]`` (``thread_time``: ~2 us a call; the process-wide clock
    sums every thread of the process and costs far more with the renderer's and numba's pools)."""
    fn = getattr(obj, name)

    def wrapper(*a, **k):
        t = time.perf_counter()
        c = time.thread_time() if cpu is not None else 0.0
        out = fn(*a, **k)
        bucket[name] += time.perf_counter() - t
        if cpu is not None:
            cpu[name] += time.thread_time() - c
        return out

    setattr(obj, name, wrapper)


class TimedDetector:
    """Wraps a detector and accumulates the wall time spent in it."""

    def __init__(self, det):
        self.det, self.seconds = det, 0.0

    def reset(self, **kw):
        self.det.reset(**kw)

    def __call__(self, obs):
        t = time.perf_counter()
        r = self.det(obs)
        self.seconds += time.perf_counter() - t
        return r


OUTCOME_KEYS = ("success", "spl", "e_d", "cp_d", "steps", "called_stop", "final_pose")


def outcome(res: dict) -> dict:
    """The part of an episode's result a speed change must not move."""
    return {k: res[k] for k in OUTCOME_KEYS}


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


def build(agent: str, detector: str, tmp: str, overrides=()):
    from hydra.utils import instantiate

    from polo.testing import compose_config

    cfg = compose_config([f"agent={agent}", f"detector={detector}", *overrides], tmp)
    return (instantiate(cfg.sim), instantiate(cfg.detector), instantiate(cfg.mapper),
            instantiate(cfg.agent), float(cfg.runner.checked_distance))


def measure_agent(name: str, args, tmp: str, overrides=()) -> dict:
    """Steps/s and ms per step by component (wall and CPU) of ``name`` on the val episodes."""
    from polo.episode import run_episode

    sim, det, mapper, agent, checked = build(name, args.detector, tmp,
                                             [*args.overrides, *overrides])
    eps = sim.episodes("val", args.episodes + 1)
    # warm-up episode: numba caches, house compile, first GL context
    run_episode(sim=sim, detector=det, mapper=mapper, agent=agent, episode=eps[-1], max_steps=20,
                checked_distance=checked)
    bucket: dict = defaultdict(float)
    cpu: dict = defaultdict(float)
    timed(sim, "step", bucket)
    if mapper is not None:
        timed(mapper, "update", bucket)
    timed(agent, "act", bucket, cpu)  # act runs on this thread only (1 numba / torch thread)
    timed_det = TimedDetector(det)
    steps, loop, loop_cpu, wall = 0, 0.0, 0.0, 0.0
    outcomes = []
    prof = cProfile.Profile() if args.profile else None
    for ep in eps[: args.episodes]:
        if prof is not None:
            prof.enable()
        c0 = time.process_time()
        res = run_episode(sim=sim, detector=timed_det, mapper=mapper, agent=agent, episode=ep,
                          max_steps=args.max_steps or None, checked_distance=checked)
        c1 = time.process_time()
        if prof is not None:
            prof.disable()
        wall += res["wall_time_s"]
        steps += res["steps"]
        loop += res["steps"] / res["steps_per_s"]
        # CPU of the loop: the episode's CPU less its reset's share (reset is timed in wall only)
        loop_cpu += (c1 - c0) * (1.0 - res["reset_time_s"] / max(res["wall_time_s"], 1e-9))
        outcomes.append({"episode_id": ep.episode_id, **outcome(res)})
    row: dict = {}
    if prof is not None:
        print(f"{name}: profile of {steps} steps (own time, top {args.top})")
        row["profile"] = profile_rows(prof, steps, args.top)
    bucket["detector"] = timed_det.seconds
    n = max(steps, 1)
    per = {k: round(1000 * v / n, 3) for k, v in bucket.items()}
    per["other_incl_coverage_metrics"] = round(1000 * loop / n - sum(per.values()), 3)
    # CPU: the whole loop (process clock, twice an episode) and act (its thread's clock)
    cpu_act = 1000 * cpu["act"] / n
    per_cpu = {"act": round(cpu_act, 3), "fixed": round(1000 * loop_cpu / n - cpu_act, 3)}
    sps = steps / loop if loop > 0 else float("nan")
    row.update({
        "steps": steps,
        "steps_per_s": round(sps, 1),
        "cpu_steps_per_s": round(steps / loop_cpu, 1) if loop_cpu > 0 else float("nan"),
        "ratio_vs_ovmm_baseline": round(sps / OVMM_BASELINE_STEPS_PER_S, 2),
        "ms_per_step": per,
        "cpu_ms_per_step": per_cpu,
        "fixed_ms_per_step": round(sum(v for k, v in per.items() if k != "act"), 3),
        "cpu_fixed_ms_per_step": per_cpu["fixed"],
        "s_per_episode": round(wall / max(args.episodes, 1), 2),
        "whole_episodes": not args.max_steps,
        "outcomes": outcomes,
    })
    print(f"{name:>14}: {sps:6.1f} steps/s wall, {row['cpu_steps_per_s']:6.1f} CPU "
          f"(fixed {row['fixed_ms_per_step']:.2f} / CPU {row['cpu_fixed_ms_per_step']:.2f} ms; "
          f"{per})", flush=True)
    return row


def load_avg() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def measure(args) -> dict:
    import torch

    torch.set_num_threads(int(THREADS))
    out: dict = {"benchmark": "agent_loop", "threads": int(THREADS), "cores": os.cpu_count(),
                 "episodes": args.episodes, "max_steps": args.max_steps,
                 "ovmm_baseline_steps_per_s": OVMM_BASELINE_STEPS_PER_S, "agents": {}}
    out["overrides"], out["peer"] = list(args.overrides), args.peer
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.agents.split(","):
            row = measure_agent(name, args, tmp)
            if "profile" in row:
                out.setdefault("profile", {})[name] = row.pop("profile")
            out["agents"][name] = row
            if args.peer:  # the same agent with the peer's overrides, in this process
                peer = measure_agent(f"{name}", args, tmp, args.peer)
                peer.pop("profile", None)
                peer["steps_per_s_ratio_vs_plain"] = round(
                    peer["steps_per_s"] / max(row["steps_per_s"], 1e-9), 3)
                peer["cpu_act_ms_ratio_vs_plain"] = round(
                    peer["cpu_ms_per_step"]["act"] / max(row["cpu_ms_per_step"]["act"], 1e-9), 3)
                out["agents"][f"{name}+peer"] = peer
                print(f"{'':>14}  with {' '.join(args.peer)}: steps/s x"
                      f"{peer['steps_per_s_ratio_vs_plain']}, act CPU x"
                      f"{peer['cpu_act_ms_ratio_vs_plain']}", flush=True)
    if args.project:
        out["projection"] = project_table(out["agents"], args.table_episodes, args.cores)
    out["load_avg_1min"] = load_avg()
    return out


# ---------------------------------------------------------------------- before / after
def _git(*cmd: str, cwd: Path = ROOT) -> str:
    r = subprocess.run(["git", *cmd], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"agent_loop: git {' '.join(cmd)} failed: {r.stderr.strip() or r.stdout.strip()}")
    return r.stdout.strip()


def _child(tree: Path, agent: str, args) -> dict:
    """This script, run against the code of ``tree`` for one agent; its JSON line."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--agents", agent,
           "--detector", args.detector, "--episodes", str(args.episodes),
           "--max-steps", str(args.max_steps)]
    env = dict(os.environ, POLO_BENCH_TREE=str(tree))
    r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    if r.returncode != 0 or not lines:
        tail = (r.stderr or r.stdout).strip().splitlines()[-1:] or ["no output"]
        sys.exit(f"agent_loop: {agent} on {tree} failed (exit {r.returncode}): {tail[0]}")
    return json.loads(lines[-1])["agents"][agent]


def compare(args) -> dict:
    """Run the measurement against ``--baseline`` and this tree, agent by agent."""
    base_rev = _git("rev-parse", "--short", args.baseline)
    head_rev = _git("rev-parse", "--short", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    trees = {}
    with tempfile.TemporaryDirectory(prefix="polo_baseline_") as tmp:
        base_tree = Path(tmp) / base_rev
        _git("worktree", "add", "--detach", "--quiet", str(base_tree), base_rev)
        try:
            trees = {"baseline": base_tree, "current": ROOT}
            rows: dict = {"baseline": {}, "current": {}}
            for k, agent in enumerate(args.agents.split(",")):
                order = ["baseline", "current"] if k % 2 == 0 else ["current", "baseline"]
                for which in order:
                    rows[which][agent] = _child(trees[which], agent, args)
                    r = rows[which][agent]
                    print(f"  {which:>8} {agent:>14}: {r['steps_per_s']:6.1f} steps/s wall, "
                          f"{r['cpu_steps_per_s']:6.1f} CPU", flush=True)
        finally:
            _git("worktree", "remove", "--force", str(base_tree))
    out = {"benchmark": "agent_loop_compare", "baseline": base_rev,
           "current": head_rev + ("+dirty" if dirty else ""), "episodes": args.episodes,
           "max_steps": args.max_steps, "detector": args.detector, "threads": int(THREADS),
           "cores": os.cpu_count(), "agents": {}}
    print(f"\nbaseline {out['baseline']} vs current {out['current']} ({args.episodes} val "
          f"episodes per agent, {THREADS} thread(s), load {load_avg()})")
    hdr = (f"{'agent':>14} | {'steps/s old':>11} {'new':>6} {'x':>5} | {'CPU steps/s old':>15} "
           f"{'new':>6} {'x':>5} | {'CPU fixed ms old':>16} {'new':>6} | {'CPU act ms old':>14} "
           f"{'new':>6} | episodes identical")
    print(hdr)
    print("-" * len(hdr))
    for agent in args.agents.split(","):
        b, c = rows["baseline"][agent], rows["current"][agent]
        pairs = list(zip(b["outcomes"], c["outcomes"], strict=True))
        same = sum(x == y for x, y in pairs)
        diff = [y["episode_id"] for x, y in pairs if x != y]
        out["agents"][agent] = {
            "baseline": b, "current": c,
            "speedup_wall": round(c["steps_per_s"] / b["steps_per_s"], 3),
            "speedup_cpu": round(c["cpu_steps_per_s"] / b["cpu_steps_per_s"], 3),
            "episodes_identical": same, "episodes_differing": diff,
        }
        a = out["agents"][agent]
        print(f"{agent:>14} | {b['steps_per_s']:11.1f} {c['steps_per_s']:6.1f} "
              f"{a['speedup_wall']:5.2f} | {b['cpu_steps_per_s']:15.1f} "
              f"{c['cpu_steps_per_s']:6.1f} "
              f"{a['speedup_cpu']:5.2f} | {b['cpu_fixed_ms_per_step']:16.2f} "
              f"{c['cpu_fixed_ms_per_step']:6.2f} | {b['cpu_ms_per_step']['act']:14.2f} "
              f"{c['cpu_ms_per_step']['act']:6.2f} | {same}/{len(c['outcomes'])}"
              + (f" (differ: {', '.join(diff)})" if diff else ""))
    out["load_avg_1min"] = load_avg()
    return out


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
    ap.add_argument("--baseline", metavar="REV",
                    help="also run the same measurement on git revision REV (checked out beside "
                         "this tree) and print old vs new with ratios and an episode check")
    ap.add_argument("--json-out", type=Path, help="also write the JSON result to this file")
    ap.add_argument("--overrides", nargs="*", default=[],
                    help="Hydra overrides for every agent (e.g. agent.look_around=goals)")
    ap.add_argument("--peer", nargs="*", default=None,
                    help="also measure each agent with these extra overrides in the same "
                         "process and print the ratio (e.g. "
                         "'agent.scorer.elevation_deg=[-57.1,-2.9]')")
    args = ap.parse_args()
    if args.episodes < 1:
        ap.error("--episodes must be at least 1")
    if args.baseline and (args.profile or args.project):
        ap.error("--baseline compares speed and outcomes; run --profile / --project on their own")
    out = compare(args) if args.baseline else measure(args)
    text = json.dumps(out)
    if args.json_out:
        args.json_out.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
