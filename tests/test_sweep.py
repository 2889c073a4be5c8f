"""Multiruns through the real entry point end with the results table (table callback).

joblib runs jobs in parallel; episode shards of one row merge into one table row; failed jobs are
listed in the table. The cluster launchers run the same sharded jobs: the Slurm launcher's plugin
(submitit) through its local executor, and Ray on a local cluster (slow; the ray extra)."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=ROOT, timeout=600):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, str(ROOT / "run.py"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def table_rows(sweep: Path) -> list[dict]:
    with open(sweep / "table.csv") as f:
        return list(csv.DictReader(f))


def assert_table_files(sweep: Path) -> None:
    for name in ("table.md", "table.csv", "curves.png"):
        assert (sweep / name).stat().st_size > 0, name
    assert (sweep / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_multirun_ends_with_table(tmp_path):
    r = run("-m", "agent=random,oracle", "runner.episodes=2", "runner.max_steps=40",
            "runner.progress=false", f"hydra.sweep.dir={tmp_path}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert len([d for d in tmp_path.iterdir() if (d / "episodes.jsonl").exists()]) == 2
    assert_table_files(tmp_path)
    rows = {row["agent"]: row for row in table_rows(tmp_path)}
    assert set(rows) == {"random", "oracle"}
    assert all(row["episodes"] == "2" and row["status"] == "ok" for row in rows.values())
    assert "| Oracle" in (tmp_path / "table.md").read_text()


def test_joblib_two_jobs_shards_merge_into_one_row(tmp_path):
    r = run("-m", "agent=random", "runner.episodes=4", "runner.max_steps=30",
            "runner.shard=0,1", "runner.num_shards=2", "hydra/launcher=joblib",
            "hydra.launcher.n_jobs=2", "runner.progress=false", f"hydra.sweep.dir={tmp_path}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in r.stderr + r.stdout
    run_dirs = sorted(d.name for d in tmp_path.iterdir() if (d / "episodes.jsonl").exists())
    assert len(run_dirs) == 2 and all("runner.shard=" in d for d in run_dirs)
    [row] = table_rows(tmp_path)
    assert row["agent"] == "random" and row["episodes"] == "4"
    assert sorted(row["run_dirs"].split(";")) == run_dirs


def test_failed_job_is_listed_and_sweep_goes_on(tmp_path):
    r = run("-m", "agent=random", "runner.episodes=1", "runner.max_steps=20,0",
            "runner.progress=false", f"hydra.sweep.dir={tmp_path}")
    assert r.returncode == 1, r.stderr[-3000:]  # the sweep finishes, then reports the failure
    assert (tmp_path / "agent=random,runner.max_steps=0" / "error.txt").exists()
    md = (tmp_path / "table.md").read_text()
    assert "## Failed jobs" in md and "runner.max_steps=0" in md and "runner.max_steps" in md
    statuses = sorted(row["status"] for row in table_rows(tmp_path))
    assert statuses == ["failed", "ok"]


def test_table_runner_from_the_command_line(tmp_path):
    r = run("runner=table", f"runner.sweep_dir={tmp_path / 'missing'}",
            f"hydra.run.dir={tmp_path / 'out'}")
    assert r.returncode == 2
    assert "runner.sweep_dir" in r.stderr and "does not exist" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def assert_shard_jobs_ran(sweep: Path, log: str, shards: int = 2) -> None:
    """Every shard job wrote its own episode, with this tree's code, into one table row."""
    from polo.provenance import source_hash

    runs = sorted(d for d in sweep.iterdir() if (d / "episodes.jsonl").exists())
    assert [d.name.endswith(f"runner.shard={i}") for i, d in enumerate(runs)] == [True] * shards
    records = [json.loads(line) for d in runs for line in (d / "episodes.jsonl").read_text()
               .splitlines()]
    assert len({r["episode_id"] for r in records}) == len(records) == shards
    assert {r["code_hash"] for r in records} == {source_hash()}, log[-3000:]
    assert_table_files(sweep)
    [row] = table_rows(sweep)
    assert row["episodes"] == str(shards) and row["status"] == "ok"


SHARDED = ("-m", "agent=random", "runner.episodes=2", "runner.max_steps=20", "runner.shard=0,1",
           "runner.num_shards=2", "runner.progress=false")


def test_submitit_local_launcher(tmp_path):
    """The Slurm launcher's plugin (submitit) through its local executor: hydra/launcher=
    slurm_local, the same per-job resources as hydra/launcher=slurm (about 10 s: fast suite)."""
    r = run(*SHARDED, "hydra/launcher=slurm_local", "hydra.launcher.timeout_min=10",
            f"hydra.sweep.dir={tmp_path}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / ".submitit").is_dir()
    assert len(list((tmp_path / ".submitit").glob("*/*_submitted.pkl"))) == 2
    assert_shard_jobs_ran(tmp_path, r.stdout + r.stderr)


@pytest.mark.slow
def test_ray_launcher_on_a_local_cluster(tmp_path):
    """hydra/launcher=ray_local starts a local Ray cluster (2 CPUs) and runs one job per task."""
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e '.[ray]')")
    pytest.importorskip("hydra_plugins.hydra_ray_launcher",
                        reason="the ray extra is not installed (pip install -e '.[ray]')")
    r = run(*SHARDED, "hydra/launcher=ray_local", "hydra.launcher.ray.init.num_cpus=2",
            f"hydra.sweep.dir={tmp_path}")
    log = r.stdout + r.stderr
    assert r.returncode == 0, log[-3000:]
    assert "Ray Launcher is launching 2 jobs" in log
    assert_shard_jobs_ran(tmp_path, log)


@pytest.mark.slow
def test_default_sweep_dir_gets_table_and_is_resumable(tmp_path):
    # what a user types (python run.py -m agent=...), shrunk; the default sweep dir is named after
    # the command, so typing it again resumes there
    args = ("-m", "agent=fbe,random", "runner.episodes=1", "runner.max_steps=20",
            "runner.progress=false")
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    [sweep] = list((tmp_path / "multirun").iterdir())
    assert sweep.name == "agent=fbe,random,runner.max_steps=20"  # not how many, nor progress
    names = sorted(d.name for d in sweep.iterdir() if d.is_dir() and d.name != ".jobs")
    assert names == ["agent=fbe,runner.max_steps=20", "agent=random,runner.max_steps=20"]
    assert_table_files(sweep)
    assert {row["agent"] for row in table_rows(sweep)} == {"fbe", "random"}
    first = {n: (sweep / n / "episodes.jsonl").read_bytes() for n in names}
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert len(list((tmp_path / "multirun").iterdir())) == 1
    assert {n: (sweep / n / "episodes.jsonl").read_bytes() for n in names} == first
    # more episodes: the same sweep dir, extended (the first episodes are not run again)
    r = run(*args[:2], "runner.episodes=2", *args[3:], cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert len(list((tmp_path / "multirun").iterdir())) == 1
    for n in names:
        assert (sweep / n / "episodes.jsonl").read_bytes().startswith(first[n])
        assert len((sweep / n / "episodes.jsonl").read_text().splitlines()) == 2


def test_a_sweep_sharing_its_dir_is_judged_on_its_own_jobs(tmp_path):
    """Another sweep's job that is still running in the same sweep dir (locked, part-way) neither
    fails this sweep nor gets an error.txt from a job of this one that its lock refused."""
    from polo.rundir import RunDirLock
    from polo.sweep_jobs import JOBS_DIR
    from polo.testing import eval_runner

    fast = ["agent=random", "runner.episodes=1", "runner.max_steps=8", "runner.progress=false",
            "runner.split=val"]
    other = tmp_path / "other"
    eval_runner(other, fast).run()
    request = json.loads((other / "run_request.json").read_text())
    request["episode_ids"].append("val_h20000_e001")  # part-way: one of two episodes recorded
    (other / "run_request.json").write_text(json.dumps(request))
    lock = RunDirLock(other)
    lock.acquire()  # as the other sweep's job holds it while it runs
    try:
        r = run("-m", *fast, f"hydra.sweep.dir={tmp_path}")
        assert r.returncode == 0, r.stderr[-3000:]
        [mine] = list((tmp_path / JOBS_DIR).glob("*/job_00000.json"))
        assert json.loads(mine.read_text())["state"] == "ok"
        r = run("-m", *fast, f"hydra.sweep.dir={tmp_path}", "hydra.sweep.subdir=other")
        assert r.returncode == 1 and "another process" in r.stdout + r.stderr
        assert not (other / "error.txt").exists()  # nothing written into a dir it does not hold
    finally:
        lock.release()
    [row] = table_rows(tmp_path)  # the two run dirs hold one config: one row, not failed
    assert "other" in row["run_dirs"].split(";") and row["status"].startswith("incomplete")
