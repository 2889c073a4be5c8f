"""Code version and run identity recorded with every result.

Two identities are recorded with every episode:

* ``code_version``: ``<package version>+<git commit>[-dirty]``, for humans (which commit).
* ``code_hash``: a hash of what decides behaviour (:func:`source_hash`): the Python modules a
  run can execute (``run.py``, ``runners/`` and every module of ``polo/`` they or a config's
  ``_target_`` import, transitively, function-local imports included), every ``conf/`` YAML and
  the shipped checkpoints in ``polo/assets/``. Python counts by its syntax tree without
  docstrings, YAML by its parsed content and ``# @package`` line, so comments, docstrings and
  formatting are no code change; nor are docs, tests, benchmarks, scripts and the modules no run
  imports (``polo.testing``). Resuming a run dir (or building a table row) from episodes of two
  different ``code_hash`` values is refused unless asked (``runner.accept_code_change=true``).
"""

from __future__ import annotations

import ast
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
    "agent.detection_target": None,
    "agent.approach_sources": "any",
    "agent.confirm_stop": None,
    "sim.success_cells": "navigable",
    "agent.scorer.elevation_deg": None,
    "agent.scorer.floor_is_obstacle": True,
    "agent.scorer.column_prob": "max",
    "mapper.checked_for_good": None,
    "mapper.checked_rule": "floor",
    "mapper.unsupported_goal": "checked",
    "mapper.detected_miss_scale": 1.0,
    "mapper.support_memory": 0.0,
    "mapper.support_memory_share": 0.0,
    "mapper.support_memory_frames": 1,
    "mapper.far_checks": None,
    "agent.spent_gain": None,
    "agent.spent_radius": 0.75,
    "planner.fine_clearance": False,
    "agent.planner.fine_clearance": False,
    "planner.tight_speed": None,
    "agent.planner.tight_speed": None,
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
    cfg.pop("protocol", None)  # only sources of interpolations: their values count where they land
    cfg.pop("paths", None)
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


# what a run executes or loads: its entry points (the import closure is followed from these and
# from the config's _target_ modules), the config tree and the shipped checkpoints
BEHAVIOUR_ENTRIES = ("run.py", "runners/*.py")
BEHAVIOUR_GLOBS = ("conf/**/*.yaml", "polo/assets/**/*.pt", "polo/assets/**/*.zip")
PACKAGES = ("polo", "runners")


_DOC_OWNERS = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)


def _module_file(root: Path, dotted: str) -> Path | None:
    """The source file of module ``dotted`` under ``root`` (a module or a package's __init__)."""
    base = root.joinpath(*dotted.split("."))
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported(root: Path, path: Path, tree: ast.AST) -> set[Path]:
    """Files of this project that ``tree`` (the module at ``path``) imports anywhere in it, the
    packages above each included; drops the docstrings of ``tree`` on the way."""
    here = _module_name(root, path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, _DOC_OWNERS):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import module`
    out = set()
    for name in names:
        if name.split(".")[0] not in PACKAGES:
            continue
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # the module and every package above it
            f = _module_file(root, ".".join(parts[:k]))
            if f is not None:
                out.add(f)
    return out


def _yaml_fingerprint(path: Path) -> bytes:
    import yaml

    text = path.read_text()
    package = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("# @package")]
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    return json.dumps([package, yaml.load(text, Loader=loader)], sort_keys=True,
                      default=str).encode()


def _targets(root: Path, yamls: list[Path]) -> set[Path]:
    """Module files named by the ``_target_`` values of the config tree."""
    out = set()
    for y in yamls:
        for line in y.read_text().splitlines():
            key, _, value = line.strip().partition(":")
            if key.lstrip("- ") == "_target_":
                dotted = value.split("#")[0].strip().strip("'\"")
                while dotted and _module_file(root, dotted) is None:
                    dotted = dotted.rpartition(".")[0]
                if dotted and dotted.split(".")[0] in PACKAGES:
                    out |= _imported(root, root / "run.py", ast.parse(f"import {dotted}"))
    return out


def behaviour_files(root: Path | None = None) -> dict[Path, bytes]:
    """Every behaviour file under ``root`` (the checkout) with the bytes that stand for it in
    :func:`source_hash`: Python files of the import closure as their syntax tree without
    docstrings, YAML as parsed content, checkpoints as their bytes."""
    root = Path(polo.__file__).resolve().parent.parent if root is None else Path(root)
    data = sorted({p for g in BEHAVIOUR_GLOBS for p in root.glob(g) if p.is_file()})
    todo = [p for g in BEHAVIOUR_ENTRIES for p in sorted(root.glob(g)) if p.is_file()]
    todo += sorted(_targets(root, [p for p in data if p.suffix == ".yaml"]))
    seen: dict[Path, bytes] = {}
    while todo:
        path = todo.pop()
        if path in seen or "__pycache__" in path.parts:
            continue
        tree = ast.parse(path.read_bytes(), filename=str(path))
        todo.extend(sorted(_imported(root, path, tree) - seen.keys()))  # (drops docstrings)
        seen[path] = ast.dump(tree, include_attributes=False).encode()  # docstrings dropped
    for path in data:
        seen[path] = _yaml_fingerprint(path) if path.suffix == ".yaml" else path.read_bytes()
    return dict(sorted(seen.items()))


def tree_hash(root: Path) -> str:
    """16 hex digits of SHA-256 over the relative path and fingerprint of every behaviour file
    of the checkout at ``root`` (:func:`behaviour_files`), in sorted order."""
    root = Path(root)
    h = hashlib.sha256()
    for path, body in behaviour_files(root).items():
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(body + b"\0")
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def source_hash() -> str:
    """:func:`tree_hash` of this checkout. Same behaviour, same hash, on any machine with the
    same Python minor version (the syntax tree's form is the interpreter's)."""
    return tree_hash(Path(polo.__file__).resolve().parent.parent)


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
    import numba
    import torch

    return {"precision": effective_precision(agent), "torch_threads": torch.get_num_threads(),
            "numba_threads": int(numba.get_num_threads()), "cpu": cpu_features(),
            "versions": package_versions()}


def record_precision(record: dict) -> str:
    """The effective precision of a results record: its ``runtime.precision``; records written
    before it was recorded are ``fp32`` unless the agent has a network that could run in bf16
    (POLoNet: ``unrecorded``, since ``precision: auto`` chose per machine)."""
    p = (record.get("runtime") or {}).get("precision")
    if p:
        return str(p)
    return "unrecorded" if str(record.get("agent")) == "polonet" else "fp32"


# -- what a run loads and computes with: part of its identity ----------------------------------
# the packages whose versions can change a number (the interpreter's is in the code hash)
IDENTITY_PACKAGES = ("torch", "numba", "numpy", "mujoco")


def file_digest(data: bytes) -> str:
    """16 hex digits of SHA-256 over a loaded file's bytes (a run's ``inputs.files``)."""
    return hashlib.sha256(data).hexdigest()[:16]


def package_versions() -> dict:
    """The installed versions of :data:`IDENTITY_PACKAGES` (None: not installed)."""
    import importlib.metadata as md

    out = {}
    for pkg in IDENTITY_PACKAGES:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def loaded_files(*components) -> dict:
    """``{config key: digest}`` of every file the components (and their scorers) loaded, as they
    declare it in a ``loaded_files`` mapping (POLoNet's checkpoint, the RL agent's policy)."""
    out: dict = {}
    for c in components:
        for obj in (c, getattr(c, "scorer", None)):
            out.update(getattr(obj, "loaded_files", None) or {})
    return dict(sorted(out.items()))


def run_inputs(agent, *others) -> dict:
    """What beyond config and code decides a run's numbers: the digests of the files its
    components loaded (:func:`loaded_files`), the versions of the numeric packages, the render
    backend (``MUJOCO_GL``) and the agent's effective precision. Every record carries it
    (``inputs``); resuming with other inputs is refused like other code."""
    return {"files": loaded_files(agent, *others), "versions": package_versions(),
            "render": os.environ.get("MUJOCO_GL") or "default",
            "precision": effective_precision(agent)}


def record_inputs(record: dict) -> dict:
    """The ``inputs`` of a results record. Records written before they were recorded yield what
    their ``runtime`` holds (package versions, precision); their files and render backend are
    unknown and left out, so they compare only on what they recorded."""
    if isinstance(record.get("inputs"), dict):
        return record["inputs"]
    out: dict = {"precision": record_precision(record)}
    versions = (record.get("runtime") or {}).get("versions")
    if isinstance(versions, dict):
        out["versions"] = {k: versions.get(k) for k in IDENTITY_PACKAGES if k in versions}
    return out


def input_changes(old: dict, new: dict) -> list[str]:
    """What differs between two :func:`record_inputs` (``torch 2.13.0 -> 2.14.0``,
    ``scorer.checkpoint 1a2b... -> 3c4d...``), on the entries both know."""
    out = []
    for group in ("files", "versions"):
        a, b = old.get(group), new.get(group)
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{k} {a[k]} -> {b[k]}" for k in sorted(a.keys() & b.keys()) if a[k] != b[k]]
            out += [f"{k} added" for k in sorted(b.keys() - a.keys()) if group == "files"]
            out += [f"{k} dropped" for k in sorted(a.keys() - b.keys()) if group == "files"]
    for key, name in (("render", "MUJOCO_GL"), ("precision", "precision")):
        if key in old and key in new and old[key] != new[key]:
            out.append(f"{name} {old[key]} -> {new[key]}")
    return out
