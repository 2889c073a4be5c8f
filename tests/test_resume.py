"""Resume and integrity of eval runs, through the real entry point: a run
killed with SIGKILL, plus a half-written line, resumes to exactly the requested episodes."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["agent=random", "runner.episodes=4", "runner.max_steps=60", "runner.split=val",
        "runner.progress=false"]


def _cmd(run_dir: Path) -> list[str]:
    return [sys.executable, "run.py", *ARGS, f"hydra.run.dir={run_dir}"]


def _env() -> dict:
    return {**os.environ, "MUJOCO_GL": "egl"}


def test_killed_run_resumes_exactly_once(tmp_path):
    run_dir = tmp_path / "run"
    results = run_dir / "episodes.jsonl"
    proc = subprocess.Popen(_cmd(run_dir), cwd=ROOT, env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and results.read_bytes().count(b"\n") >= 1:
                break
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)  # no cleanup, no flush: a crash
    finally:
        proc.wait(timeout=30)
    raw = results.read_bytes()
    complete = raw[: raw.rfind(b"\n") + 1]  # what had landed before the kill
    n_before = complete.count(b"\n")
    assert 1 <= n_before < 4  # killed with episodes still to run
    # a crash in the middle of a write leaves half a line behind
    with open(results, "ab") as f:
        f.write(b'{"episode_id": "val_h2000')

    r = subprocess.run(_cmd(run_dir), cwd=ROOT, env=_env(), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "corrupt trailing line" in r.stderr  # reported, then skipped
    after = results.read_bytes()
    assert after.startswith(complete)  # earlier records unchanged byte for byte
    records = [json.loads(line) for line in after.splitlines()]
    ids = [rec["episode_id"] for rec in records]
    assert len(ids) == 4 and len(set(ids)) == 4
    # every record carries the code version; the run dir the resolved config
    assert all(rec["code_version"] for rec in records)
    run_config = json.loads((run_dir / "run_config.json").read_text())
    assert run_config["agent"]["name"] == "random" and run_config["runner"]["max_steps"] == 60
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["episodes"] == 4 and summary["config"]["runner"]["split"] == "val"

    # re-running the finished command runs nothing and changes nothing
    r = subprocess.run(_cmd(run_dir), cwd=ROOT, env=_env(), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert results.read_bytes() == after
