"""Code version and run identity recorded with every result.

Two identities are recorded with every episode:

* ``code_version``: ``<package version>+<git commit>[-dirty]``, for humans (which commit).
* ``code_hash``: a hash of the files that decide behaviour (:func:`source_hash`): the Python
  sources of ``polo/`` and ``runners/``, ``run.py``, every ``conf/`` YAML and the shipped
  checkpoints in ``polo/assets/``. Docs, tests, benchmarks and scripts are not part of it, so a
  commit that only touches those does not count as a code change. Resuming a run dir (or building
  a table row) from episodes of two different ``code_hash`` values is refused unless asked
  (``runner.accept_code_change=true``).
"""

from __future__ import annotations

import functools
import hashlib
import json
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


# config keys that may change between a run and its resumption (they do not change results)
RESUMABLE_KEYS = ("runner.episodes", "runner.progress", "runner.num_workers", "runner.output_dir",
                  "runner.recorder", "runner.logger", "runner.accept_code_change", "recorder",
                  "logger", "objective", "runner.seed_records", "runner.trace")


# options added after results were published, at the value that keeps the earlier behaviour:
# at that value a key is left out of a run's identity, so the configs of those results (which
# lack the key) and today's hash alike; set to anything else it counts (docs/search.md)
NEUTRAL_KEYS = {
    "agent.block_stalled_passage": False,
    "agent.look_around": "none",
    "agent.approach_guard": False,
    "agent.stop_at_rejected": False,
    "agent.stop_in_view": False,
    "agent.approach_reach": None,
    "sim.success_cells": "navigable",
    "agent.scorer.elevation_deg": None,
    "mapper.checked_for_good": None,
    "mapper.checked_rule": "floor",
    "agent.spent_gain": None,
    "agent.spent_radius": 0.75,
    "planner.fine_clearance": False,
    "agent.planner.fine_clearance": False,
}


def _pop(cfg: dict, key: str, only_if=None, check: bool = False) -> None:
    node = cfg
    parts = key.split(".")
    for p in parts[:-1]:
        node = node.get(p, {}) if isinstance(node, dict) else {}
    if isinstance(node, dict) and parts[-1] in node:
        if not check or node[parts[-1]] == only_if:
            node.pop(parts[-1])


def strip_config(cfg: dict) -> dict:
    """A copy of a resolved config without the resumable keys, the :data:`NEUTRAL_KEYS` at their
    neutral values and the ``hydra`` node: what identifies the results a run dir holds."""
    cfg = json.loads(json.dumps(cfg, default=str))
    for key in RESUMABLE_KEYS:
        _pop(cfg, key)
    for key, neutral in NEUTRAL_KEYS.items():
        for where in (key, f"runner.{key}"):  # runners hold their components' nodes too
            _pop(cfg, where, neutral, check=True)
    cfg.pop("hydra", None)
    cfg.pop("protocol", None)  # only a source of interpolations: its values count where they land
    return cfg


def digest(obj, n: int = 16) -> str:
    """``n`` hex digits of SHA-256 over ``obj`` as canonical JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:n]


def config_hash(cfg: dict) -> str:
    """16 hex digits identifying a resolved config (without the resumable keys)."""
    return digest(strip_config(cfg))


SHARD_KEYS = ("shard", "num_shards")  # of the runner node: which episodes, not how each runs


def unsharded_config(cfg: dict) -> dict:
    """``cfg`` as its unsharded run would have it (``runner.shard=0``, ``runner.num_shards=1``):
    the shards of one row share it, so their records share :func:`unsharded_config_hash`."""
    cfg = json.loads(json.dumps(cfg, default=str))
    runner = cfg.get("runner")
    if isinstance(runner, dict) and all(k in runner for k in SHARD_KEYS):
        runner["shard"], runner["num_shards"] = 0, 1
    return cfg


def unsharded_config_hash(cfg: dict) -> str:
    """:func:`config_hash` of :func:`unsharded_config`: the hash published records carry
    (``scripts/publish_records.py``), equal to ``config_hash`` for an unsharded run."""
    return config_hash(unsharded_config(cfg))


BEHAVIOUR_GLOBS = ("polo/**/*.py", "polo/assets/**/*.pt", "polo/assets/**/*.zip",
                   "runners/**/*.py", "run.py", "conf/**/*.yaml")


@functools.lru_cache(maxsize=1)
def source_hash() -> str:
    """16 hex digits of SHA-256 over the relative path and bytes of every behaviour file
    (:data:`BEHAVIOUR_GLOBS`), in sorted order. Same files, same hash, on any machine."""
    root = Path(polo.__file__).resolve().parent.parent
    files = sorted({p for g in BEHAVIOUR_GLOBS for p in root.glob(g)
                    if p.is_file() and "__pycache__" not in p.parts})
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(root).as_posix().encode() + b"\0")
        h.update(p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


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


# -- the machine's part of a result ------------------------------------------------------------
# CPU flags that can change a number: native bf16 (POLoNet's optional bf16 autocast) and the SIMD
# width numba and oneDNN compile for (fast-math reductions may be vectorised differently)
CPU_FLAGS = ("avx2", "avx512f", "avx512_bf16", "amx_bf16", "amx_tile")


@functools.lru_cache(maxsize=1)
def cpu_features() -> dict:
    """The :data:`CPU_FLAGS` this CPU has, its model name, and the CPU name LLVM (numba) targets."""
    flags: set[str] = set()
    model = "?"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags") and not flags:
                    flags = set(line.split(":", 1)[1].split())
                elif line.startswith("model name") and model == "?":
                    model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        import llvmlite.binding as llvm

        target = llvm.get_host_cpu_name()
    except Exception:  # noqa: BLE001 - informative only
        target = "?"
    return {"model": model, "llvm_target": target,
            "flags": [f for f in CPU_FLAGS if f in flags]}


def effective_precision(obj) -> str:
    """The arithmetic an agent decides in: its scorer's (or its own) resolved ``precision``
    (``bf16`` / ``fp32``); agents without a network decide in fp32/fp64 (``fp32``)."""
    for o in (getattr(obj, "scorer", None), obj):
        p = getattr(o, "precision", None)
        if isinstance(p, str):
            return p
    return "fp32"


def runtime(agent=None) -> dict:
    """What of the machine and its libraries can change a result: the agent's effective precision,
    torch's and numba's thread counts, the CPU features of :func:`cpu_features` and the versions
    of the numeric packages. Every record and summary carries it (``runtime``)."""
    import importlib.metadata as md

    import numba
    import torch

    versions = {}
    for pkg in ("torch", "numba", "numpy", "mujoco"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = None
    return {"precision": effective_precision(agent), "torch_threads": torch.get_num_threads(),
            "numba_threads": int(numba.get_num_threads()), "cpu": cpu_features(),
            "versions": versions}


def record_precision(record: dict) -> str:
    """The effective precision of a results record: its ``runtime.precision``; records written
    before it was recorded are ``fp32`` unless the agent has a network that could run in bf16
    (POLoNet: ``unrecorded``, since ``precision: auto`` chose per machine)."""
    p = (record.get("runtime") or {}).get("precision")
    if p:
        return str(p)
    return "unrecorded" if str(record.get("agent")) == "polonet" else "fp32"
