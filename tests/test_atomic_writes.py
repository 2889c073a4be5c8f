"""Atomic writes: a reader never sees half a file, two writers never collide, a failed write
leaves the previous version and no temporary file behind."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from polo.results import atomic_path, write_records, write_text_atomic

WRITER = """
import sys
from polo.results import write_text_atomic
for i in range(300):
    write_text_atomic(sys.argv[1], sys.argv[2] * 1000)
"""


def test_two_processes_writing_one_file_never_collide(tmp_path):
    target = tmp_path / "table.md"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(target), tag],
                              stderr=subprocess.PIPE, text=True) for tag in ("a", "b")]
    errors = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errors
    assert target.read_text() in ("a" * 1000, "b" * 1000)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.md"]  # no temporary left


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "summary.json"
    write_text_atomic(target, "old")
    with pytest.raises(OSError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise OSError(28, "No space left on device")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]
    # an interrupted write (Ctrl-C) as well
    with pytest.raises(KeyboardInterrupt), atomic_path(target, ".png") as tmp:
        assert tmp.name.endswith(".tmp.png") and tmp.parent == target.parent
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert target.read_text() == "old" and len(list(tmp_path.iterdir())) == 1


def test_records_archive_is_atomic_and_deterministic(tmp_path: Path):
    recs = [{"episode_id": "e1", "success": 1.0}]
    write_records(tmp_path / "a.jsonl.gz", recs)
    write_records(tmp_path / "b.jsonl.gz", recs)
    assert (tmp_path / "a.jsonl.gz").read_bytes() == (tmp_path / "b.jsonl.gz").read_bytes()
    assert len(list(tmp_path.iterdir())) == 2
