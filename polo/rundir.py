"""A run directory's own rules, shared by the runners that write one (eval, datagen, demos):
one process per dir (an advisory lock), one line on why a dir of other code is refused, one line
on a dir that cannot be written, and file names made from episode ids.

:class:`RunDir` puts them together for a directory of episode records that belongs to exactly one
resolved config and one code version:

* ``run_config.json`` holds the config; every record carries its hash (``config_hash``), so a
  directory whose config file is missing or corrupt is still checked record by record, and a
  different config pointed at it is refused instead of mixing results;
* every record carries ``code_hash`` (:func:`polo.provenance.source_hash`) and ``inputs``
  (:func:`polo.provenance.run_inputs`); resuming with other code or inputs is refused unless
  ``accept_code_change``;
* an advisory lock (``.lock``) keeps a second process from appending to the same directory;
* ``run_request.json`` lists the episodes the latest command asked for, so the summary and the
  results table agree on which episodes count and the table can mark a run as incomplete.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import traceback
from collections.abc import Callable
from pathlib import Path

from polo.errors import ConfigError, PoloError, RunDirBusy
from polo.provenance import (
    config_hash,
    display_path,
    input_changes,
    record_inputs,
    source_hash,
    strip_config,
    unsharded_config_hash,
)
from polo.results import (
    append_jsonl,
    check_episodes,
    jsonable,
    read_episodes,
    read_records,
    write_text_atomic,
)

log = logging.getLogger(__name__)


def safe_name(episode_id: str) -> str:
    """``episode_id`` with every character a file name should not hold replaced by ``_``."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in str(episode_id))


class RunDirLock:
    """Advisory exclusive lock on ``<run dir>/<name>`` (``fcntl.flock``; released when the
    process ends, however it ends). A second process on the same run dir (``what``: on the same
    shard of it) gets a one-line error."""

    def __init__(self, run_dir: Path, name: str = ".lock", what: str = "this run dir"):
        self.path = Path(run_dir) / name
        self.what = what
        self._fd: int | None = None

    def acquire(self) -> None:
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            other = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise RunDirBusy(f"{display_path(self.path.parent)}: another process (pid "
                                f"{other}) is running in {self.what}; wait for it or choose "
                                "another hydra.run.dir") from None
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None


def lock_dir(path: Path, name: str = ".lock", what: str = "this run dir") -> RunDirLock:
    """Create ``path`` and take its lock ``name`` (:class:`RunDirLock`); a busy or unwritable
    dir is one line."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        lock = RunDirLock(path, name, what)
        lock.acquire()
    except OSError as exc:
        raise results_write_error(path, exc) from None
    return lock


def other_code_line(where: str, done: list[dict], mine: str, *, seeded: bool) -> str:
    """Why a run dir holding episodes of other code is refused, and the three ways on: run the
    commit that wrote them (a git worktree), start afresh, or mix them."""
    other = sorted({str(r.get("code_hash")) for r in done if r.get("code_hash") != mine})
    versions = {str(r.get("code_version", "")).partition("+")[2] for r in done
                if r.get("code_hash") != mine} - {""}
    commits = sorted({v.removesuffix("-dirty") for v in versions})
    dirty = any(v.endswith("-dirty") for v in versions)
    by = (f", run by commit {', '.join(commits)}{' with uncommitted changes' if dirty else ''}"
          if commits else "")
    same = (f"extend them with that code (git worktree add ../polo-{commits[0]} {commits[0]}, "
            "and run there), " if len(commits) == 1 and not dirty else "")
    fresh = ("start afresh with runner.seed_records=null" if seeded
             else "resume in a new hydra.run.dir")
    return (f"{where} holds episodes of other code (code_hash {', '.join(other)}{by}; this code "
            f"is {mine}); {same}{fresh}, or pass runner.accept_code_change=true to mix them")


def results_write_error(path: Path, exc: OSError) -> PoloError:
    """A one-line error for a results directory that cannot be written."""
    why = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
           errno.EROFS: "read-only file system", errno.EACCES: "permission denied",
           errno.EPERM: "permission denied"}.get(exc.errno, exc.strerror or str(exc))
    return PoloError(f"cannot write results to {display_path(path)}: {why} (episodes already "
                     "written are kept; free space or fix permissions and re-run to resume)")


class ShardDir:
    """A directory of per-episode files that the shard jobs of one run share (datagen's pairs,
    demos' files): each job holds the lock of its shard (``.lock-J-of-K``) while it runs, so
    two processes never write the same shard's files, and an unwritable or busy directory is one
    line. Use as a context manager around the job."""

    def __init__(self, path: str | Path, *, shard: int = 0, num_shards: int = 1):
        self.path = Path(path)
        self.shard, self.num_shards = int(shard), int(num_shards)
        self._lock: RunDirLock | None = None

    def __enter__(self) -> ShardDir:
        self._lock = lock_dir(self.path, f".lock-{self.shard}-of-{self.num_shards}",
                              f"shard {self.shard} of {self.num_shards} of this dir")
        return self

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            self._lock.release()


class RunDir:
    """A run directory of episode records (``episodes.jsonl``) that one config and one code
    version own (the module's rules).

    Args:
        path: the directory (created by :meth:`lock`).
        config: the resolved config, stored as ``run_config.json`` and hashed into every record.
        accept_code_change: resume a dir whose episodes came from other code or inputs instead of
            refusing.
    """

    def __init__(self, path: str | Path, *, config: dict, accept_code_change: bool):
        self.path = Path(path)
        self.config = config
        self.accept_code_change = bool(accept_code_change)
        self.config_hash = config_hash(config)
        self._lock: RunDirLock | None = None

    @property
    def episodes_path(self) -> Path:
        return self.path / "episodes.jsonl"

    def lock(self) -> None:
        """Create the dir and take its lock (a busy or unwritable dir is one line)."""
        self._lock = lock_dir(self.path)

    def release(self) -> None:
        if self._lock is not None:
            self._lock.release()

    def claim(self, inputs: dict, *, seed_records: Path | None,
              wanted: Callable[[], set[str]]) -> list[dict]:
        """Check that the dir's episodes (if any) are this config's, this code's and of these
        ``inputs``, store the config; return the episodes already recorded. An empty dir first
        takes the records of ``seed_records`` that belong to it (:meth:`seed`; ``wanted()``: the
        episode ids of this run)."""
        where = display_path(self.path)
        cfg_path = self.path / "run_config.json"
        mine = strip_config(self.config)
        if seed_records is not None and not self.episodes_path.exists():
            self.seed(seed_records, wanted)
        done, _ = read_episodes(self.episodes_path, repair=True)
        theirs = None
        if cfg_path.exists():
            try:
                theirs = strip_config(json.loads(cfg_path.read_text()))
            except ValueError:
                log.warning("%s: corrupt run_config.json; checking the records instead", where)
        if done:
            if theirs is not None and theirs != mine:
                raise ConfigError("hydra.run.dir", f"{where} holds results of a different "
                                  "config; choose another hydra.run.dir (results are never "
                                  "mixed or overwritten)")
            foreign = [r for r in done if r.get("config_hash") != self.config_hash]
            # legacy records without a hash are trusted only with a matching run_config.json
            if any(r.get("config_hash") is not None or theirs is None for r in foreign):
                raise ConfigError("hydra.run.dir", f"{where} holds {len(foreign)} episode(s) "
                                  "of another config (their config_hash differs); choose "
                                  "another hydra.run.dir (results are never mixed)")
            mine_code = source_hash()
            other = sorted({str(r.get("code_hash")) for r in done
                            if r.get("code_hash") != mine_code})
            if other and not self.accept_code_change:
                raise ConfigError("runner.accept_code_change",
                                  other_code_line(where, done, mine_code, seeded=False))
            changed = sorted({c for r in done
                              for c in input_changes(record_inputs(r), inputs)})
            if changed and not self.accept_code_change:
                raise ConfigError("runner.accept_code_change", f"{where} holds episodes run "
                                  f"with other inputs ({'; '.join(changed[:4])}"
                                  f"{'; ...' if len(changed) > 4 else ''}); resume in a new "
                                  "hydra.run.dir, or pass runner.accept_code_change=true to "
                                  "mix them")
        self.write_json("run_config.json", mine, sort_keys=True)
        return done

    def seed(self, path: Path, wanted: Callable[[], set[str]]) -> None:
        """Copy the records of ``path`` that belong to this run (this config, the episode ids
        ``wanted()``) into its empty episodes file; a missing file starts from scratch."""
        if not path.is_file():
            log.info("runner.seed_records: %s not found; starting from scratch", path)
            return
        records = check_episodes(read_records(path), display_path(path))
        ids = wanted()
        # published records carry the row's unsharded hash, so every shard finds its own
        ours = {self.config_hash, unsharded_config_hash(self.config)}
        mine = [{**r, "config_hash": self.config_hash} for r in records
                if r.get("config_hash") in ours and r.get("episode_id") in ids]
        log.info("runner.seed_records: %d of %d records of %s belong to this run", len(mine),
                 len(records), display_path(path))
        here = source_hash()
        if not self.accept_code_change and any(r.get("code_hash") != here for r in mine):
            # refused before a record is copied: the run dir stays empty, the message exact
            raise ConfigError("runner.accept_code_change", other_code_line(
                f"runner.seed_records {display_path(path)}", mine, here, seeded=True))
        for r in mine:
            self.append(r)

    def append(self, record: dict) -> None:
        """Append one finished record to ``episodes.jsonl``."""
        try:
            append_jsonl(self.episodes_path, record)
        except OSError as exc:
            raise results_write_error(self.path, exc) from None

    def write_json(self, name: str, obj, sort_keys: bool = False) -> None:
        """Write ``obj`` as strict JSON (NaN -> null), atomically (tmp file + rename)."""
        try:
            write_text_atomic(self.path / name, json.dumps(
                jsonable(obj), indent=1, sort_keys=sort_keys, default=str, allow_nan=False))
        except OSError as exc:
            raise results_write_error(self.path, exc) from None

    def write_error(self) -> None:
        """The traceback being handled, to ``error.txt`` (a full or read-only disk: skipped, the
        error itself is reported by the caller)."""
        try:
            write_text_atomic(self.path / "error.txt", traceback.format_exc())
        except OSError:
            pass
