"""A run directory's own rules, shared by the runners that write one (eval, datagen, demos):
one process per dir (an advisory lock), one line on why a dir of other code is refused, one line
on a dir that cannot be written, and file names made from episode ids."""

from __future__ import annotations

import errno
import os
from pathlib import Path

from polo.errors import PoloError, RunDirBusy
from polo.provenance import display_path


def safe_name(episode_id: str) -> str:
    """``episode_id`` with every character a file name should not hold replaced by ``_``."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in str(episode_id))


class RunDirLock:
    """Advisory exclusive lock on ``<run dir>/.lock`` (``fcntl.flock``; released when the
    process ends, however it ends). A second process on the same run dir gets a one-line error."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / ".lock"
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
                                f"{other}) is running in this run dir; wait for it or choose "
                                "another hydra.run.dir") from None
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None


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
