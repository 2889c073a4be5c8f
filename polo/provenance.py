"""Code version and run identity recorded with every result (DESIGN section 13)."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import polo


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``<package version>+<git commit>[-dirty]`` when run from a git checkout."""
    root = Path(polo.__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
        return f"{polo.__version__}+{commit}{'-dirty' if dirty else ''}"
    except (OSError, subprocess.SubprocessError):
        return polo.__version__


def display_path(path) -> str:
    """``path`` relative to the working directory when it lies inside it (committed results and
    shipped checkpoints carry no machine paths), else absolute."""
    p = os.path.abspath(str(path))
    rel = os.path.relpath(p)
    return p if rel.startswith("..") else rel


def strip_cwd(obj):
    """A copy of a JSON-like ``obj`` with the working directory removed from every string
    (``<cwd>/outputs/x`` -> ``outputs/x``)."""
    cwd = os.getcwd().rstrip("/") + "/"
    if isinstance(obj, str):
        return obj.replace(cwd, "")
    if isinstance(obj, dict):
        return {k: strip_cwd(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strip_cwd(v) for v in obj]
    return obj
