"""The library never depends on the application: nothing under polo/ imports runners/."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_library_does_not_import_runners():
    offenders = []
    for path in (ROOT / "polo").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f"{path.relative_to(ROOT)}: {n}" for n in names
                          if n == "runners" or n.startswith("runners.")]
    assert not offenders, offenders
