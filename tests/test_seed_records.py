"""``runner.seed_records``: a run dir starts from committed (compressed) records, so a published
table resumes on a new machine instead of starting over."""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _run(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, "run.py", "agent=random", "runner.max_steps=5",
                           "runner.progress=false", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=180)


def _records(run_dir: Path) -> list[dict]:
    return [json.loads(x) for x in (run_dir / "episodes.jsonl").read_text().splitlines()]


def test_an_empty_run_dir_resumes_from_compressed_records(tmp_path):
    from polo.tools.publish_records import main as publish

    first = tmp_path / "sweep" / "+row=random"
    res = _run("runner.episodes=2", f"hydra.run.dir='{first}'")
    assert res.returncode == 0, res.stderr[-2000:]
    assert publish([str(tmp_path / "sweep"), str(tmp_path / "pub")]) == 0
    published = tmp_path / "pub" / "episodes_random.jsonl.gz"
    with gzip.open(published, "rt") as f:
        assert sorted(json.loads(x)["episode_id"] for x in f) == sorted(
            r["episode_id"] for r in _records(first))
    before = published.read_bytes()
    assert publish([str(tmp_path / "sweep"), str(tmp_path / "pub")]) == 0
    assert published.read_bytes() == before  # same records, same bytes

    # same config, one episode more: the two published records are taken, one episode runs
    again = tmp_path / "again"
    res = _run("runner.episodes=3", f"runner.seed_records={published}", f"hydra.run.dir={again}")
    assert res.returncode == 0, res.stderr[-2000:]
    recs = _records(again)
    assert len(recs) == 3
    assert sorted(recs[:2], key=lambda r: r["episode_id"]) == sorted(
        _records(first), key=lambda r: r["episode_id"])
    assert recs[2]["episode_id"] not in {r["episode_id"] for r in recs[:2]}

    # another config (another step limit): nothing is taken, every episode runs
    other = tmp_path / "other"
    res = _run("runner.episodes=2", "runner.max_steps=6", f"runner.seed_records={published}",
               f"hydra.run.dir={other}")
    assert res.returncode == 0, res.stderr[-2000:]
    assert [r["finished_at"] for r in _records(other)] != [r["finished_at"] for r in recs[:2]]
    assert all(r["config_hash"] != recs[0]["config_hash"] for r in _records(other))


def test_shards_of_a_row_publish_one_row_and_each_shard_resumes_from_it(tmp_path):
    """A row run in shards (different ``runner.shard``) is published as one row: its records
    carry the unsharded config's hash, ``runner=table`` shows one row, and a shard (or the
    unsharded run) seeded from the archive takes its own episodes back instead of re-running
    them."""
    from polo.tools.publish_records import main as publish

    sweep = tmp_path / "sweep"
    for k in (0, 1):
        res = _run("runner.episodes=4", f"runner.shard={k}", "runner.num_shards=2",
                   f"hydra.run.dir='{sweep}/+row=random,runner.shard={k}'")
        assert res.returncode == 0, res.stderr[-2000:]
    shard_hashes = {r["config_hash"] for k in (0, 1)
                    for r in _records(sweep / f"+row=random,runner.shard={k}")}
    assert len(shard_hashes) == 2  # a run dir's own hash names its shard
    assert publish([str(sweep), str(tmp_path / "pub")]) == 0
    published = tmp_path / "pub" / "episodes_random.jsonl.gz"
    with gzip.open(published, "rt") as f:
        recs = [json.loads(x) for x in f]
    assert len(recs) == 4 and len({r["config_hash"] for r in recs}) == 1
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    res = subprocess.run([sys.executable, "run.py", "runner=table",
                          f"runner.sweep_dir={tmp_path / 'pub'}",
                          f"hydra.run.dir={tmp_path / 'table_run'}"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr[-2000:]
    table = (tmp_path / "pub" / "table.md").read_text()
    random_rows = [ln for ln in table.splitlines() if ln.startswith("| Random |")]
    assert random_rows and all("[config" not in ln and "| 4 |" in ln for ln in random_rows)

    whole = tmp_path / "whole"  # the unsharded run: all four taken, nothing re-run
    res = _run("runner.episodes=4", f"runner.seed_records={published}", f"hydra.run.dir={whole}")
    assert res.returncode == 0, res.stderr[-2000:]
    assert sorted(r["finished_at"] for r in _records(whole)) == sorted(
        r["finished_at"] for r in recs)
    assert {r["config_hash"] for r in _records(whole)} == {recs[0]["config_hash"]}
    one = tmp_path / "one"  # shard 1 of 2 takes back its two episodes, under its own hash
    res = _run("runner.episodes=4", "runner.shard=1", "runner.num_shards=2",
               f"runner.seed_records={published}", f"hydra.run.dir={one}")
    assert res.returncode == 0, res.stderr[-2000:]
    mine = _records(one)
    assert len(mine) == 2 and {r["config_hash"] for r in mine} == (
        {r["config_hash"] for r in _records(sweep / "+row=random,runner.shard=1")})
    assert {r["finished_at"] for r in mine} <= {r["finished_at"] for r in recs}


def test_a_corrupt_records_file_is_one_line_and_a_missing_one_starts_afresh(tmp_path):
    bad = tmp_path / "episodes_x.jsonl.gz"
    bad.write_bytes(b"\x1f\x8b not really gzip")
    res = _run("runner.episodes=1", f"runner.seed_records={bad}", f"hydra.run.dir={tmp_path / 'a'}")
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "episodes_x.jsonl.gz" in lines[0] and "unreadable" in lines[0]
    res = _run("runner.episodes=1", f"runner.seed_records={tmp_path / 'none.jsonl.gz'}",
               f"hydra.run.dir={tmp_path / 'b'}")
    assert res.returncode == 0 and len(_records(tmp_path / "b")) == 1


def test_records_of_other_code_are_refused_before_a_record_is_copied(tmp_path):
    """A fresh clone whose code differs from the committed records': one line naming the commit
    that ran them and the three ways on, and nothing copied into the run dir."""
    first = tmp_path / "first"
    assert _run("runner.episodes=1", f"hydra.run.dir={first}").returncode == 0
    [rec] = _records(first)
    published = tmp_path / "episodes_random.jsonl.gz"
    with gzip.open(published, "wt") as f:
        f.write(json.dumps({**rec, "code_hash": "0123456789abcdef",
                            "code_version": "0.1.0+91a51bedd5b6"}) + "\n")
    run_dir = tmp_path / "seeded"
    res = _run("runner.episodes=1", f"runner.seed_records={published}", f"hydra.run.dir={run_dir}")
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert res.returncode == 2 and len(lines) == 1, res.stderr[-2000:]
    assert "run by commit 91a51bedd5b6" in lines[0]
    assert "git worktree add ../polo-91a51bedd5b6 91a51bedd5b6" in lines[0]
    assert "runner.seed_records=null" in lines[0] and "runner.accept_code_change=true" in lines[0]
    assert not (run_dir / "episodes.jsonl").exists()
    res = _run("runner.episodes=1", f"runner.seed_records={published}", f"hydra.run.dir={run_dir}",
               "runner.accept_code_change=true")
    assert res.returncode == 0 and _records(run_dir)[0]["code_hash"] == "0123456789abcdef"
