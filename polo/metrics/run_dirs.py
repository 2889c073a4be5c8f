"""Reading a sweep directory: every job's run dir (records, error line, run config, latest
request) and the committed, compressed record files (:func:`find_run_dirs`)."""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from polo.errors import DataFileError
from polo.provenance import strip_config
from polo.results import read_episodes


@dataclass
class RunDir:
    """One job's directory as found in the sweep."""

    path: Path
    records: list[dict] = field(default_factory=list)
    corrupt_lines: list[int] = field(default_factory=list)
    error: str | None = None  # last line of error.txt (or why the results file is unreadable)
    config: dict | None = None  # flattened run_config.json without the shard keys (None: absent)
    requested: list[str] | None = None  # episode ids of the latest request (None: unknown)

    @property
    def missing(self) -> list[str]:
        """Requested episodes without a record."""
        have = {r.get("episode_id") for r in self.records}
        return [e for e in (self.requested or []) if e not in have]


_EXC_LINE = re.compile(r"^[\w.]+(Error|Exception|Interrupt|Exit)\b")


def _error_line(path: Path) -> str:
    """The innermost exception line of a traceback (Hydra appends context after it)."""
    lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    if not lines:
        return "error.txt is empty"
    line = next((ln for ln in reversed(lines) if _EXC_LINE.match(ln)), lines[-1])
    return line if len(line) <= 300 else line[:297] + "..."


def _read_archives(sweep_dir: Path) -> list[RunDir]:
    """Committed, compressed records (``episodes*.jsonl.gz``): one run each, read as they are (no
    run config or request beside them; rows are told apart by the records' ``config_hash``)."""
    from polo.errors import DataFileError
    from polo.results import check_episodes, read_records

    out = []
    for gz in sorted(sweep_dir.rglob("episodes*.jsonl.gz")):
        run = RunDir(path=gz.with_name(gz.name.removesuffix(".jsonl.gz")))
        try:
            run.records = check_episodes(read_records(gz), gz.name)
        except DataFileError as exc:
            run.error = f"{gz.name}: unreadable ({str(exc).split(': ', 1)[-1]})"
        out.append(run)
    return out


def find_run_dirs(sweep_dir: Path, exclude: Path | None = None) -> list[RunDir]:
    """Every directory under ``sweep_dir`` with an episodes.jsonl or an error.txt, plus every
    compressed record file ``episodes*.jsonl.gz`` (published results)."""
    dirs = {p.parent for name in ("episodes.jsonl", "error.txt") for p in sweep_dir.rglob(name)}
    out = []
    for d in sorted(dirs):
        rel = d.relative_to(sweep_dir)
        if any(part.startswith(".") for part in rel.parts):  # .submitit, .hydra
            continue
        if exclude is not None and d == exclude:
            continue
        run = RunDir(path=d)
        err, summary = d / "error.txt", d / "summary.json"
        # an error.txt older than summary.json is from an attempt that a re-run then completed
        if err.exists() and not (summary.exists()
                                 and summary.stat().st_mtime >= err.stat().st_mtime):
            run.error = _error_line(err)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # corrupt trailing lines are reported in the table
            try:
                run.records, run.corrupt_lines = read_episodes(d / "episodes.jsonl")
            except DataFileError as exc:
                run.error = run.error or str(exc)
        run.config = _run_config(d)
        try:
            run.requested = [str(e) for e in
                             json.loads((d / "run_request.json").read_text())["episode_ids"]]
        except (OSError, ValueError, KeyError, TypeError):
            run.requested = None
        out.append(run)
    return out + _read_archives(sweep_dir)


# keys that differ between the shards of one row, or that never change a result
_SHARD_KEYS = ("runner.shard", "runner.num_shards", "runner.labels.beta")


def _flatten(node, prefix: str = "") -> dict:
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: json.dumps(node, sort_keys=True) if isinstance(node, list) else node}


def _run_config(run_dir: Path) -> dict | None:
    try:
        cfg = json.loads((run_dir / "run_config.json").read_text())
    except (OSError, ValueError):
        return None
    flat = _flatten(strip_config(cfg))
    return {k: v for k, v in flat.items() if k not in _SHARD_KEYS}


def incomplete_runs(runs: list[RunDir]) -> list[RunDir]:
    """Runs (without an error) that recorded only part of their latest request."""
    return [r for r in runs if r.error is None and r.missing]
