"""Every published results dir re-derives from its committed records with the command its README
gives: the rebuilt ``ablation.md`` / ``table.md`` are the committed ones, byte for byte.

The commands are read from the READMEs under ``docs/results/`` (so an edit there is what is run),
pointed at the committed dir and written into a temporary one; a table or ablation that was
edited by hand, or a change of the code that renders it, fails here until the file is rebuilt.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


def _commands(pattern: str) -> list[tuple[str, str]]:
    """(README, command) for each documented line of ``pattern`` that reads a committed dir."""
    out = set()
    for readme in sorted(RESULTS.rglob("README.md")):
        text = re.sub(r"\\\n\s*", " ", readme.read_text())
        for m in re.finditer(pattern, text):
            out.add((str(readme.relative_to(ROOT)), " ".join(m.group(0).split())))
    return sorted(out)


ABLATIONS = [(r, c) for r, c in _commands(
    r"python scripts/stall_ablation\.py docs/results/[^\s`]+(?: --baseline [\w,-]+)?(?=[\s`])")
    if "--publish" not in c]
TABLES = _commands(r"python run\.py runner=table runner\.sweep_dir=docs/results/[^\s`]+"
                   r"(?: runner\.accept_code_change=true)?(?=[\s`])")


def test_the_rebuild_commands_are_found():
    dirs = {c.split()[2] for _, c in ABLATIONS}
    assert {"docs/results/stall_ablation", "docs/results/stall_ablation/floor2d",
            "docs/results/stall_ablation/support2d",
            "docs/results/stall_ablation/lambda2d",
            "docs/results/stall_ablation/lambda001",
            "docs/results/stall_ablation/sources"} <= dirs, dirs
    assert "docs/results/test200" in {c.split("runner.sweep_dir=")[1].split()[0]
                                      for _, c in TABLES}


@pytest.mark.parametrize("readme,command", ABLATIONS, ids=[c.split()[2] for _, c in ABLATIONS])
def test_a_published_ablation_rebuilds_from_its_records(tmp_path, readme, command, capsys):
    from polo.tools.stall_ablation import main

    words = command.split()[2:]
    committed = ROOT / words[0] / "ablation.md"
    assert committed.is_file(), f"{readme}: {committed.relative_to(ROOT)} missing"
    out = tmp_path / "ablation.md"
    assert main([str(ROOT / words[0]), *words[1:], "--out", str(out)]) == 0
    capsys.readouterr()
    assert out.read_text() == committed.read_text(), (
        f"{committed.relative_to(ROOT)} is not what `{command}` writes: rebuild it")


def _table_case(readme: str, command: str):
    """Table II itself in the fast suite; the older tables (a subprocess of ~15 s each) slow."""
    sweep = command.split("runner.sweep_dir=")[1].split()[0]
    marks = () if sweep == "docs/results/test200" else (pytest.mark.slow,)
    return pytest.param(readme, command, id=sweep, marks=marks)


@pytest.mark.parametrize("readme,command", [_table_case(r, c) for r, c in TABLES])
def test_a_published_table_rebuilds_from_its_records(tmp_path, readme, command):
    words = command.split()[2:]
    sweep = next(w for w in words if w.startswith("runner.sweep_dir=")).split("=", 1)[1]
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, str(ROOT / "run.py"), *words,
                           f"runner.output_dir={tmp_path}", f"hydra.run.dir={tmp_path}/hydra"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    committed = ROOT / sweep / "table.md"
    assert (tmp_path / "table.md").read_text() == committed.read_text(), (
        f"{sweep}/table.md is not what `{command}` writes: rebuild it")
