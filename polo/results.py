"""Results files: append-only ``episodes.jsonl`` with crash-safe writes, and its reader."""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import warnings
from pathlib import Path

from polo.errors import DataFileError


def jsonable(obj):
    """A JSON-safe copy: numpy scalars/arrays as Python values, NaN floats as None."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, float) and not math.isfinite(obj):  # NaN/inf -> null: strict JSON
        return None
    return obj


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ""):
    """Yield a temporary path beside ``path`` to write the new file to; on success it replaces
    ``path`` (a rename: readers never see half a file), on any error it is removed and the
    previous version stays. The name is unique to the writer (``.<name>.<pid>.<random>.tmp``
    plus ``suffix``, e.g. ``.png`` for writers that go by the extension), so two processes
    writing one file never share a temporary file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def append_jsonl(path: str | Path, record: dict) -> None:
    """Append one record and flush it to disk (a crash loses at most the record in flight)."""
    line = json.dumps(jsonable(record), separators=(",", ":"))
    with open(path, "a", encoding="utf-8") as f:
        f.write(line + "\n")
        f.flush()
        os.fsync(f.fileno())


def write_records(path: str | Path, records: list[dict]) -> None:
    """Write ``records`` gzip-compressed (``.jsonl.gz``, what :func:`read_records` reads) with a
    fixed timestamp and sorted keys, so the same records give the same bytes; atomically."""
    import gzip
    import io

    path = Path(path)
    buf = io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0) as f:
        for r in records:
            f.write((json.dumps(r, separators=(",", ":"), sort_keys=True) + "\n").encode())
    write_bytes_atomic(path, buf.getvalue())


def read_records(path: str | Path) -> list[dict]:
    """Every record of a ``.jsonl`` or gzip-compressed ``.jsonl.gz`` file (published results);
    DataFileError naming the file if it cannot be read."""
    import gzip

    path = Path(path)
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rt", encoding="utf-8") as f:
                lines = f.read().splitlines()
        else:
            lines = path.read_text(encoding="utf-8").splitlines()
        records = [json.loads(line) for line in lines if line.strip()]
    except (OSError, ValueError, EOFError) as exc:
        raise DataFileError(f"{path}: unreadable records file ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    if not all(isinstance(r, dict) for r in records):
        raise DataFileError(f"{path}: unreadable records file (a line is not a JSON object)")
    return records


# numbers every episode record holds; a record where one is null, NaN or inf is refused
EPISODE_NUMBERS = ("success", "spl", "e_d", "cp_d", "path_length", "steps")


def check_episodes(records: list[dict], where: str | Path) -> list[dict]:
    """``records`` when each is one episode with finite numbers (:data:`EPISODE_NUMBERS`) and no
    episode id repeats within one config (``config_hash``), else DataFileError naming the file,
    the episode and the field: a summary and a table must count the same episodes, and never a
    null as a failure."""
    seen: dict[tuple, int] = {}
    for i, r in enumerate(records, 1):
        eid = r.get("episode_id")
        if not isinstance(eid, str) or not eid:
            raise DataFileError(f"{where}: record {i} has no episode_id; fix or remove it")
        for key in EPISODE_NUMBERS:
            v = r.get(key, 0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DataFileError(f"{where}: episode {eid}: {key} is {v!r}, not a number; "
                                    "fix or remove its line")
        key = (r.get("config_hash"), eid)
        if key in seen:
            raise DataFileError(f"{where}: episode {eid} is recorded twice (records {seen[key]} "
                                f"and {i}); remove one")
        seen[key] = i
    return records


def read_episodes(path: str | Path, *, repair: bool = False) -> tuple[list[dict], list[int]]:
    """:func:`read_jsonl` of a run dir's ``episodes.jsonl``, checked (:func:`check_episodes`)."""
    records, bad = read_jsonl(path, repair=repair)
    return check_episodes(records, path), bad


def read_jsonl(path: str | Path, *, repair: bool = False) -> tuple[list[dict], list[int]]:
    """Read records; return (records, numbers of corrupt lines).

    A corrupt *trailing* line (a crash mid-write) is reported with a warning and skipped; with
    ``repair`` it is also cut from the file so later appends stay line-aligned. A corrupt line in
    the middle means the file was damaged otherwise: that raises DataFileError naming the line.
    """
    path = Path(path)
    if not path.exists():
        return [], []
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    records: list[dict] = []
    bad: list[int] = []
    good_end = 0
    offset = 0
    for i, line in enumerate(lines):
        end = offset + len(line) + 1
        if line.strip():
            try:
                rec = json.loads(line)
                if not isinstance(rec, dict):
                    raise ValueError("not an object")
                if bad:
                    raise DataFileError(
                        f"{path}: line {bad[0]} is corrupt but later lines are valid; "
                        "fix or remove that line"
                    )
                records.append(rec)
                good_end = min(end, len(raw))
            except (ValueError, UnicodeDecodeError):
                bad.append(i + 1)
        offset = end
    if bad:
        warnings.warn(
            f"{path}: skipped corrupt trailing line {bad[0]} (an interrupted write)", stacklevel=2
        )
        if repair:
            with open(path, "r+b") as f:
                f.truncate(good_end)
    return records, bad
