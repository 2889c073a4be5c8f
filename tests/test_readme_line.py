"""The README's example of the main job's closing line is what the main job prints on this code."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINE = re.compile(r"^(\w+: \d+ episodes \(\w+\), success [\d.]+%, SPL [\d.]+); results in "
                  r"outputs/eval/default/summary\.json$", re.M)


def test_the_readme_closing_line_is_the_main_jobs(tmp_path):
    m = LINE.search((ROOT / "README.md").read_text())
    assert m, "the README shows no closing line of `python run.py`"
    r = subprocess.run([sys.executable, "run.py", f"hydra.run.dir={tmp_path}",
                        "runner.progress=false"], cwd=ROOT, capture_output=True, text=True,
                       timeout=900, env={**os.environ, "MUJOCO_GL": "egl"})
    assert r.returncode == 0, r.stderr[-2000:]
    assert "OpenGL" not in r.stdout + r.stderr  # no INFO line of PyOpenGL's in a plain run
    last = r.stdout.strip().splitlines()[-1]
    assert last.split("; results in ")[0] == m.group(1), (last, m.group(0))
