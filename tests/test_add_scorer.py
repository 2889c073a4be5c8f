"""Adding a scorer to the results table takes one class and one YAML file.

The test writes both outside the repository (a module on PYTHONPATH and an agent YAML in an extra
Hydra search path), runs the new agent and Random through ``run.py`` into one sweep dir, and builds
the table with ``runner=table``: the new row is there, under its own name, and without a beta
because its scorer says it ignores beta.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCORER = '''
import numpy as np


class UnknownColumnsScorer:
    """Toy scorer: the number of UNKNOWN voxels in a candidate's own column (one sum)."""

    uses_beta = False

    def __init__(self, *, num_candidates: int):
        self.num_candidates = int(num_candidates)

    def select_candidates(self, mask, rng):
        cells = np.argwhere(mask)
        if len(cells) > self.num_candidates:
            cells = cells[rng.choice(len(cells), self.num_candidates, replace=False)]
        return cells.astype(np.int64)

    def sums(self, grid, candidates):
        c = np.asarray(candidates, np.int64).reshape(-1, 2)
        unknown = (grid.state == 0).sum(axis=0).astype(np.float64)
        first = unknown[c[:, 0], c[:, 1]]
        return first, np.zeros_like(first)
'''

AGENT_YAML = '''
defaults:
  - base/scorer_agent@_here_
  - _self_

name: unknown_columns
scorer:
  _target_: toy_scorer.UnknownColumnsScorer
  num_candidates: 40
'''


def _run(args: list[str], env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)


def test_a_new_scorer_runs_through_run_py_and_the_table(tmp_path):
    pkg, conf = tmp_path / "pkg", tmp_path / "conf" / "agent"
    pkg.mkdir()
    conf.mkdir(parents=True)
    (pkg / "toy_scorer.py").write_text(textwrap.dedent(SCORER))
    (conf / "unknown_columns.yaml").write_text(textwrap.dedent(AGENT_YAML))
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(pkg), str(ROOT)]))
    sweep = tmp_path / "sweep"
    common = ["runner.split=val", "runner.episodes=2", "runner.max_steps=25",
              "runner.progress=false", f"hydra.searchpath=[file://{tmp_path / 'conf'}]"]
    for agent in ("unknown_columns", "random"):
        r = _run([f"agent={agent}", *common, f"hydra.run.dir={sweep / agent}"], env)
        assert r.returncode == 0, r.stderr[-2000:]
        records = [json.loads(line) for line in
                   (sweep / agent / "episodes.jsonl").read_text().splitlines()]
        assert len(records) == 2 and all(rec["agent"] == agent for rec in records)
        assert all(rec["uses_beta"] is False for rec in records)
    r = _run(["runner=table", f"runner.sweep_dir={sweep}",
              f"hydra.run.dir={tmp_path / 'table_run'}"], env)
    assert r.returncode == 0, r.stderr[-2000:]
    md = (sweep / "table.md").read_text()
    # (labelled with its step cap: 25-step episodes are no paper row)
    row = next(line for line in md.splitlines() if line.startswith("| unknown_columns ["))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "-", row  # no beta: the scorer ignores it
    assert "| Random [runner.max_steps=25] |" in md
