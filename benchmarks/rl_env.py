"""Throughput of ``polo/ObjectNav-v0`` (simulator + detector + observation + reward).

    python benchmarks/rl_env.py [--steps 300] [override ...]   e.g.  sim.backend=raycast

Measures random-action environment steps per second in this process and with ``n_envs=2``
subprocess workers (SB3 SubprocVecEnv, forkserver), using the evaluation components from the
Hydra config. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")


def factories(overrides: list[str]) -> dict:
    """``make_sim`` / ``make_detector`` of the composed config, made as ``runner=train_rl``
    makes them."""
    from polo.config import env_components
    from polo.testing import config_node

    return env_components(config_node("sim", overrides), config_node("detector", overrides))


def bench_single(components: dict, steps: int, max_steps: int) -> float:
    import numpy as np

    from polo.rl.env import ObjectNavEnv
    from polo.testing import env_params

    env = ObjectNavEnv(**components, **env_params(episodes=4, max_steps=max_steps))
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    env.step(1)  # warm-up (first render, caches)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.integers(1, 4)))
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def bench_vec(components: dict, steps: int, max_steps: int, n_envs: int) -> float:
    import numpy as np
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from polo.rl.training import EnvFactory
    from polo.testing import env_params

    kwargs = {**env_params(episodes=4, max_steps=max_steps), **components}
    vec = SubprocVecEnv([EnvFactory(kwargs) for _ in range(n_envs)], start_method="forkserver")
    rng = np.random.default_rng(0)
    vec.seed(0)
    vec.reset()
    vec.step(np.ones(n_envs, dtype=np.int64))
    rounds = max(1, steps // n_envs)
    t0 = time.perf_counter()
    for _ in range(rounds):
        vec.step(rng.integers(1, 4, size=n_envs))
    dt = time.perf_counter() - t0
    vec.close()
    return rounds * n_envs / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="timed steps per measurement")
    ap.add_argument("--max-steps", type=int, default=500, help="episode horizon")
    ap.add_argument("--n-envs", type=int, default=2)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides (sim.*, detector=...)")
    args = ap.parse_args()
    components = factories(args.overrides)
    single = bench_single(components, args.steps, args.max_steps)
    vec = bench_vec(components, args.steps, args.max_steps, args.n_envs)
    print(f"single env: {single:.1f} steps/s; {args.n_envs} subprocess envs: {vec:.1f} steps/s")
    print(
        json.dumps(
            {
                "benchmark": "rl_env",
                "steps": args.steps,
                "overrides": args.overrides,
                "single_steps_per_s": round(single, 1),
                "vec_steps_per_s": round(vec, 1),
                "n_envs": args.n_envs,
                "vec_speedup": round(vec / single, 2),
                "cores": os.cpu_count(),
            }
        )
    )


if __name__ == "__main__":
    main()
