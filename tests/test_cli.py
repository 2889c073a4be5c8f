"""The command line: ``run.py``, ``python -m polo`` and the ``polo`` script are one program, and
``--help`` lists every runner with an example that composes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from polo.cli import INTERNAL_GROUPS, RUNNER_EXAMPLES, config_groups, help_text
from polo.config import CONF_DIR, compose

ROOT = Path(__file__).resolve().parents[1]


def test_help_names_every_runner_and_no_internal_group():
    assert set(RUNNER_EXAMPLES) == {p.stem for p in (CONF_DIR / "runner").glob("*.yaml")}
    text = help_text()
    for name, (example, _) in RUNNER_EXAMPLES.items():
        assert f"python run.py {example}" in text, name
    assert not any(g in config_groups() for g in INTERNAL_GROUPS) and "agent/base" not in text
    assert "joblib" in config_groups()["hydra/launcher"]


@pytest.mark.parametrize("runner", sorted(RUNNER_EXAMPLES))
def test_every_help_example_composes(runner):
    cfg = compose(RUNNER_EXAMPLES[runner][0].split())
    assert cfg.runner._target_.startswith("runners.")


def test_the_three_entry_points_are_one_program(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "egl"}
    for cmd in ([sys.executable, "run.py"], [sys.executable, "-m", "polo"]):
        r = subprocess.run([*cmd, "--help"], cwd=ROOT, capture_output=True, text=True, env=env,
                           timeout=120)
        assert r.returncode == 0 and r.stdout.startswith("POLo: object-goal navigation"), r.stderr
        assert "Runners (runner=<name>" in r.stdout and r.stderr == ""
    run_dir = tmp_path / "m"
    r = subprocess.run([sys.executable, "-m", "polo", "agent=random", "runner.episodes=1",
                        "runner.max_steps=3", "runner.progress=false", f"hydra.run.dir={run_dir}"],
                       cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1].startswith("random: 1 episode (val), success")
    assert (run_dir / "run.log").is_file() and (run_dir / "episodes.jsonl").is_file()
    r = subprocess.run([sys.executable, "-m", "polo", "agent=nope"], cwd=tmp_path,
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error: Could not find 'agent/nope'")
