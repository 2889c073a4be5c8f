"""Which jobs a multirun launched, and how each ended: a sweep's exit status is its own.

Two sweeps may share a sweep dir (one resumes rows while another adds some). Each multirun gets
an id when it starts (``$POLO_SWEEP_ID``, set by :class:`runners.callbacks.SweepNameCallback`;
the launchers' jobs inherit it), and every job writes one small file under
``<sweep dir>/.jobs/<id>/``: ``started`` when it begins, ``ok`` or ``failed`` (with the error's
line) when it ends. At the end the sweep reads only its own files, so another sweep's job that
is still running, or failed, does not change this one's exit status. A job whose file still says
``started`` died without ending (killed, out of memory).
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

from polo.results import write_text_atomic

log = logging.getLogger(__name__)

SWEEP_ID_ENV = "POLO_SWEEP_ID"
JOBS_DIR = ".jobs"
STATES = ("started", "ok", "failed")


# what the last multirun of this process left behind (the table callback fills it), read by the
# command line for its exit status
SWEEP_STATUS: dict = {}


def sweep_exit_code() -> int:
    """1 when the last multirun of this process had failed or incomplete jobs or its table
    could not be written, else 0."""
    bad = ("failed", "incomplete", "table_failed")
    return 1 if any(SWEEP_STATUS.get(k) for k in bad) else 0


def new_sweep_id() -> str:
    """An id no other multirun of this machine has: ``<pid>-<nanoseconds>``."""
    return f"{os.getpid()}-{time.time_ns()}"


@dataclass
class Job:
    """One launched job as its status file says."""

    num: int
    run_dir: Path
    state: str
    error: str | None = None


def _path(sweep_dir: Path, sweep_id: str, num: int) -> Path:
    return Path(sweep_dir) / JOBS_DIR / sweep_id / f"job_{int(num):05d}.json"


def record(sweep_dir, run_dir, num: int, state: str, error: str | None = None,
           sweep_id: str | None = None) -> None:
    """Write job ``num``'s state (never raises: a sweep's status must not fail its job; without a
    sweep id, e.g. under a launcher that does not pass the environment on, nothing is written)."""
    assert state in STATES, state
    sweep_id = sweep_id or os.environ.get(SWEEP_ID_ENV)
    if not sweep_id:
        return
    path = _path(Path(sweep_dir), sweep_id, num)
    body = {"num": int(num), "run_dir": os.path.abspath(str(run_dir)), "state": state,
            "error": (error or "").splitlines()[0][:500] if error else None}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps(body))
    except OSError as exc:
        log.warning("cannot record job %s's state in %s: %s", num, path.parent, exc)


def jobs_of(sweep_dir, sweep_id: str | None) -> list[Job] | None:
    """The jobs multirun ``sweep_id`` launched into ``sweep_dir``, by number; None when it left
    no status files (no id, or a launcher that does not pass the environment on)."""
    if not sweep_id:
        return None
    folder = Path(sweep_dir) / JOBS_DIR / sweep_id
    if not folder.is_dir():
        return None
    out = []
    for f in sorted(folder.glob("job_*.json")):
        try:
            d = json.loads(f.read_text())
            out.append(Job(int(d["num"]), Path(d["run_dir"]), str(d["state"]), d.get("error")))
        except (OSError, ValueError, KeyError, TypeError):
            out.append(Job(-1, f, "failed", f"unreadable job status file {f.name}"))
    return sorted(out, key=lambda j: j.num) or None


def sweep_status(sweep_dir: Path, sweep_id: str | None = None) -> dict:
    """``{"failed": [...], "incomplete": [...]}`` run dirs of the multirun ``sweep_id`` (default:
    this process's, ``$POLO_SWEEP_ID``): its own jobs only (:mod:`polo.sweep_jobs`), so a second
    sweep sharing the dir changes neither list. Without job records (a launcher that does not
    pass the environment on) every run dir of ``sweep_dir`` counts, as it did before."""
    from polo.metrics.run_dirs import find_run_dirs, incomplete_runs

    runs = find_run_dirs(sweep_dir)
    jobs = jobs_of(sweep_dir, sweep_id or os.environ.get(SWEEP_ID_ENV))
    if jobs is None:
        log.info("no job records for this sweep in %s; its status counts every run dir there",
                 sweep_dir)
        return {"failed": [str(r.path) for r in runs if r.error is not None],
                "incomplete": [str(r.path) for r in incomplete_runs(runs)]}
    ended_ok = {j.run_dir.resolve() for j in jobs if j.state == "ok"}
    # a job that failed, or never ended (killed, out of memory: its file still says started)
    return {"failed": [str(j.run_dir) for j in jobs if j.state != "ok"],
            "incomplete": [str(r.path) for r in incomplete_runs(runs)
                           if r.path.resolve() in ended_ok]}
