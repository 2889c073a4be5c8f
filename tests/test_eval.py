"""The eval runner end to end through run.py: oracle upper bound, determinism, resume."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args, timeout=300):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=env)


def read(path):
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def test_oracle_succeeds_with_spl_near_one(tmp_path):
    r = run("agent=oracle", "runner.episodes=6", "runner.split=val", f"hydra.run.dir={tmp_path}")
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] == 1.0
    assert summary["spl"] > 0.9
    assert summary["episodes"] == 6
    assert summary["code_version"] and summary["config"]["agent"]["name"] == "oracle"
    eps = read(tmp_path / "episodes.jsonl")
    required = {"episode_id", "house_seed", "agent", "beta", "detector", "success", "spl", "e_d",
                "cp_d", "path_length", "steps", "explored_curve", "checked_curve"}
    for e in eps:
        assert required <= set(e)
        assert e["code_version"] and len(e["config_hash"]) == 16
        assert e["e_d"] > 0 and len(e["explored_curve"]) >= e["steps"]
        curve = e["explored_curve"]
        assert all(a <= b + 1e-9 for a, b in zip(curve, curve[1:], strict=False))


def test_same_seed_same_metrics_and_resume(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["agent=random", "runner.split=val", "runner.max_steps=40"]
    assert run(*args, "runner.episodes=3", f"hydra.run.dir={a}").returncode == 0
    assert run(*args, "runner.episodes=3", f"hydra.run.dir={b}").returncode == 0
    strip = ("wall_time_s", "steps_per_s", "finished_at", "reset_time_s")
    ra = [{k: v for k, v in e.items() if k not in strip} for e in read(a / "episodes.jsonl")]
    rb = [{k: v for k, v in e.items() if k not in strip} for e in read(b / "episodes.jsonl")]
    assert ra == rb
    # resume: asking for more episodes runs only the missing ones
    r = run(*args, "runner.episodes=4", f"hydra.run.dir={a}")
    assert r.returncode == 0, r.stderr[-2000:]
    ids = [e["episode_id"] for e in read(a / "episodes.jsonl")]
    assert len(ids) == 4 and len(set(ids)) == 4
    # a different config pointed at the same directory is refused, results untouched
    before = (a / "episodes.jsonl").read_bytes()
    r = run("agent=oracle", "runner.split=val", "runner.episodes=4", f"hydra.run.dir={a}")
    assert r.returncode == 2 and "hydra.run.dir" in r.stderr
    assert (a / "episodes.jsonl").read_bytes() == before


def test_house_runner_writes_png_and_mjcf(tmp_path):
    r = run("runner=house", "sim.seed=7", f"hydra.run.dir={tmp_path}")
    assert r.returncode == 0, r.stderr[-2000:]
    last = r.stdout.strip().splitlines()[-1]  # the closing line names both files
    assert last.startswith("house 7: ") and "house_7.png" in last and "house_7.xml" in last
    png = tmp_path / "house_7.png"
    xml = tmp_path / "house_7.xml"
    assert png.stat().st_size > 20_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import mujoco

    mujoco.MjModel.from_xml_path(str(xml))  # the MJCF compiles


@pytest.mark.parametrize("split", ["val", "test"])
def test_shards_partition_the_split(split):
    os.environ.setdefault("MUJOCO_GL", "egl")
    from polo.testing import make_sim

    sim = make_sim()
    eps = sim.episodes(split, 12)
    shards = [[e for i, e in enumerate(eps) if i % 3 == s] for s in range(3)]
    ids = sorted(e.episode_id for sh in shards for e in sh)
    assert ids == sorted(e.episode_id for e in eps)
