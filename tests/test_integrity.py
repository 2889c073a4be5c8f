"""Results integrity: a result is never mixed with another config's or another code's, never
lost, and every bad input ends in one line. Each test is one case of the integrity issue."""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from polo.config import dirname, sweep_name_of
from polo.errors import ConfigError, PoloError, check_int
from polo.metrics.report import to_markdown
from polo.metrics.table import build_table, find_run_dirs, incomplete_runs
from polo.provenance import config_hash, source_hash
from polo.results import append_jsonl
from polo.testing import compose_config, eval_runner, run_records

ROOT = Path(__file__).resolve().parents[1]
FAST = ["agent=random", "runner.max_steps=8", "runner.progress=false", "runner.split=val"]


def _runner(run_dir: Path, *overrides):
    return eval_runner(run_dir, [*FAST, *overrides])


def _records(run_dir: Path) -> list[dict]:
    return run_records(run_dir)


def _rewrite(run_dir: Path, **changes) -> None:
    recs = [{**r, **changes} for r in _records(run_dir)]
    (run_dir / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))


def _cli(*args, env=None, cwd=ROOT, timeout=300):
    env = {**os.environ, "MUJOCO_GL": "egl", **(env or {})}
    return subprocess.run([sys.executable, str(ROOT / "run.py"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


# -- 1. run-dir names ----------------------------------------------------------------------------
def test_long_run_dir_names_stay_distinct():
    base = ",".join(f"sim.param_{i}=value_{i}" for i in range(20))
    a, b = dirname(base + ",sim.turn_deg=30"), dirname(base + ",sim.turn_deg=45")
    assert len(base) > 200 and a != b and len(a) <= 200 and len(b) <= 200
    assert dirname("agent=fbe") == "agent=fbe" and dirname("") == "default"
    # the sweep dir is named after the -m command, whatever the order of its overrides
    assert sweep_name_of(["b=1,2", "a=x"]) == sweep_name_of(["a=x", "b=1,2"]) == "a=x,b=1,2"
    assert sweep_name_of(["a=1", "hydra.launcher.n_jobs=2", "runner.episodes=5"]) == "a=1"


def test_what_is_recorded_or_logged_names_no_dir():
    # recorder and logger keys change no result: a recording added later resumes the same dir
    assert dirname("agent=fbe,recorder.episodes=5,logger.project=x") == "agent=fbe"
    assert dirname("recorder.image_every=2") == "default"
    assert dirname("+recorder.extra=1,agent=fbe") == "agent=fbe"
    # a value with commas is one item; a key that merely starts with the word is kept
    assert dirname("agent.scorer.elevation_deg=[-57.1,-2.9],recorder.episodes=1") == \
        "agent.scorer.elevation_deg=[-57.1,-2.9]"
    assert dirname("recorders=1") == "recorders=1"
    assert sweep_name_of(["agent=fbe,rl", "recorder=rerun", "recorder.episodes=2"]) == \
        "agent=fbe,rl"


# -- 2. table rows keyed on the whole config -----------------------------------------------------
def _ep(i, agent="polo_r", beta=5.0, split="test", **kw):
    return {"episode_id": f"{split}_e{i:03d}", "split": split, "agent": agent, "beta": beta,
            "detector": "detic_like", "success": 1.0, "spl": 0.5, "e_d": 2.0, "cp_d": 0.1,
            "steps": 3, "explored_curve": [1, 2, 3], "checked_curve": [0, 1, 1], **kw}


def _job(sweep: Path, name: str, records, config: dict, requested=None) -> Path:
    d = sweep / name
    d.mkdir(parents=True)
    for r in records:
        append_jsonl(d / "episodes.jsonl", r)
    (d / "run_config.json").write_text(json.dumps(config))
    if requested is not None:
        (d / "run_request.json").write_text(json.dumps({"episode_ids": requested}))
    return d


def _cfg(lam=0.1, shard=0, max_steps=None):
    return {"agent": {"name": "polo_r", "beta": 5.0, "lambda_": lam},
            "runner": {"split": "test", "shard": shard, "num_shards": 2, "max_steps": max_steps}}


def test_rows_are_keyed_on_the_whole_config_and_labelled_by_what_differs(tmp_path):
    s = tmp_path / "sweep"
    _job(s, "lam0.1_s0", [_ep(0), _ep(2)], _cfg(0.1, 0))
    _job(s, "lam0.1_s1", [_ep(1)], _cfg(0.1, 1))  # a shard of the same config: same row
    _job(s, "lam0.2", [_ep(0), _ep(1)], _cfg(0.2))
    _job(s, "steps300", [_ep(0)], _cfg(0.1, max_steps=300))
    table = build_table(s)
    rows = sorted(table.rows, key=lambda r: -len(r.episodes))
    assert [len(r.episodes) for r in rows] == [3, 2, 1]
    assert all(r.duplicates == 0 for r in rows)
    labels = [r.label for r in rows]
    assert "agent.lambda_=0.1" in labels[0] and "runner.max_steps=None" in labels[0]
    assert "agent.lambda_=0.2" in labels[1] and "runner.max_steps=300" in labels[2]
    md = to_markdown(table, {"rows": [{"agent": "polo_r", "beta": 5, "success": 20.3}]})
    assert "agent.lambda_=0.2" in md
    # the paper's number is not printed beside a row with other settings than the paper's ...
    assert "20.3" not in md


def test_a_row_capped_below_the_step_limit_is_labelled_even_alone(tmp_path):
    cfg = {**_cfg(), "sim": {"max_steps": 1250}}
    _job(tmp_path / "a", "short", [_ep(0)], {**cfg, "runner": {**cfg["runner"], "max_steps": 100}})
    _job(tmp_path / "b", "full", [_ep(0)], {**cfg, "runner": {**cfg["runner"], "max_steps": 1250}})
    paper = {"rows": [{"agent": "polo_r", "beta": 5, "success": 20.3}]}
    [short] = build_table(tmp_path / "a").rows
    assert short.label == "runner.max_steps=100"
    assert "20.3" not in to_markdown(build_table(tmp_path / "a"), paper)  # never a paper row
    [full] = build_table(tmp_path / "b").rows
    assert full.label == "" and "20.3" in to_markdown(build_table(tmp_path / "b"), paper)


def test_paper_numbers_only_beside_test_rows(tmp_path):
    s = tmp_path / "sweep"
    _job(s, "val", [_ep(0, split="val")], {"runner": {"split": "val"}})
    paper = {"rows": [{"agent": "polo_r", "beta": 5, "success": 20.3}]}
    assert "20.3" not in to_markdown(build_table(s), paper)
    _job(s, "test", [_ep(0)], {"runner": {"split": "test"}})
    assert "20.3" in to_markdown(build_table(s), paper)


# -- 3. code provenance --------------------------------------------------------------------------
def test_code_hash_covers_behaviour_files_only():
    from polo.provenance import behaviour_files

    h = source_hash()
    assert len(h) == 16 and h == source_hash()
    files = {p.relative_to(ROOT).as_posix() for p in behaviour_files()}
    for f in ("run.py", "runners/eval.py", "polo/episode.py", "polo/agents/map_agent.py",
              "polo/learning/scorer.py", "conf/config.yaml", "conf/protocol/v9.yaml",
              "polo/assets/polonet/polonet_protocol_v6.pt"):
        assert f in files, f
    assert not any(f.startswith(("tests/", "docs/", "benchmarks/", "scripts/", "polo/testing/"))
                   for f in files)


def _checkout(tmp_path: Path) -> Path:
    """A copy of the behaviour part of this checkout (no assets: they are hashed as bytes)."""
    import shutil

    dst = tmp_path / "checkout"
    for part in ("polo", "runners", "conf"):
        shutil.copytree(ROOT / part, dst / part,
                        ignore=shutil.ignore_patterns("__pycache__", "assets"))
    shutil.copy(ROOT / "run.py", dst / "run.py")
    return dst


def test_code_hash_ignores_comments_docstrings_and_modules_no_run_imports(tmp_path):
    from polo.provenance import tree_hash

    root = _checkout(tmp_path)
    base = tree_hash(root)

    def edit(rel: str, old: str, new: str) -> str:
        path = root / rel
        text = path.read_text()
        assert old in text, (rel, old)
        path.write_text(text.replace(old, new, 1))
        return tree_hash(root)

    agent = "polo/agents/map_agent.py"
    assert edit(agent, "from __future__", "# a comment\nfrom __future__") == base
    assert edit(agent, '"""Map-based agents', '"""Map-based (edited docstring) agents') == base
    assert edit("conf/protocol/v9.yaml", "approach_reach: 0.9", "approach_reach: 0.9  # c") == base
    (root / "polo" / "unused_helper.py").write_text("X = 1\n")  # no run imports it
    assert tree_hash(root) == base
    assert edit("polo/testing/grids.py", "from __future__", "X = 2\nfrom __future__") == base
    # what changes behaviour changes the hash
    changed = edit("conf/protocol/v9.yaml", "approach_reach: 0.9", "approach_reach: 0.95")
    assert changed != base
    assert edit("polo/agents/approach.py", "APPROACH_DETOUR = 1.0", "APPROACH_DETOUR = 1.5") \
        not in (base, changed)
    header = root / "conf" / "arm" / "reach.yaml"
    before = tree_hash(root)
    header.write_text(header.read_text().replace("# @package _global_", "# @package agent"))
    assert tree_hash(root) != before
    # a module only a function-local import reaches (run_episode's coverage tracker) counts
    before = tree_hash(root)
    edit("polo/metrics/coverage.py", "from __future__", "X = 2\nfrom __future__")
    assert tree_hash(root) != before


def test_resume_with_other_code_is_refused_unless_accepted(tmp_path):
    run_dir = tmp_path / "run"
    _runner(run_dir, "runner.episodes=1").run()
    rec = _records(run_dir)[0]
    assert rec["code_hash"] == source_hash() and rec["config_hash"]
    _rewrite(run_dir, code_hash="0123456789abcdef")  # as if written by other code
    with pytest.raises(ConfigError, match="runner.accept_code_change"):
        _runner(run_dir, "runner.episodes=2").run()
    assert len(_records(run_dir)) == 1  # nothing written, nothing lost
    summary = _runner(run_dir, "runner.episodes=2", "runner.accept_code_change=true").run()
    assert summary["episodes"] == 2
    assert summary["code_hashes"] == sorted(["0123456789abcdef", source_hash()])
    # and a table of that dir refuses to build a mixed row unless asked
    with pytest.raises(ConfigError, match="accept_code_change"):
        build_table(tmp_path)
    assert len(build_table(tmp_path, accept_code_change=True).rows[0].episodes) == 2


# -- 4. a missing or corrupt run_config.json ------------------------------------------------------
@pytest.mark.parametrize("damage", ["delete", "corrupt"])
def test_foreign_episodes_are_never_adopted(tmp_path, damage):
    run_dir = tmp_path / "run"
    _runner(run_dir, "runner.episodes=1").run()
    cfg = run_dir / "run_config.json"
    if damage == "delete":
        cfg.unlink()
    else:
        cfg.write_text("{not json")
    with pytest.raises(ConfigError, match="another config"):
        _runner(run_dir, "runner.episodes=1", "agent=fbe").run()
    assert len(_records(run_dir)) == 1
    # the same config still resumes: its records carry its config hash
    assert _runner(run_dir, "runner.episodes=2").run()["episodes"] == 2
    assert json.loads(cfg.read_text())["agent"]["name"] == "random"


# -- 5. one writer per run dir -------------------------------------------------------------------
def test_a_second_process_cannot_append_to_a_running_dir(tmp_path):
    from polo.rundir import RunDirLock

    first = RunDirLock(tmp_path)
    first.acquire()
    try:
        with pytest.raises(PoloError, match=f"another process \\(pid {os.getpid()}\\)"):
            RunDirLock(tmp_path).acquire()
        with pytest.raises(PoloError, match="another process"):
            _runner(tmp_path, "runner.episodes=1").run()
    finally:
        first.release()
    RunDirLock(tmp_path).acquire()  # free again once released


def test_the_shard_jobs_of_datagen_and_demos_lock_their_own_shard(tmp_path):
    from types import SimpleNamespace as NS

    from polo.rundir import ShardDir
    from polo.testing import make
    from polo.types import BaseAgent

    with ShardDir(tmp_path / "d", shard=0, num_shards=2):
        with pytest.raises(PoloError, match=r"another process .* in shard 0 of 2 of this dir"):
            ShardDir(tmp_path / "d", shard=0, num_shards=2).__enter__()
        with ShardDir(tmp_path / "d", shard=1, num_shards=2):  # another shard runs beside it
            pass
        # the runners take it before anything else (no simulator is needed to be refused)
        class Sums:  # what datagen asks of its scorer before it runs
            def sums(self, grid, cand):
                raise AssertionError("not reached")

        class Agent(BaseAgent):
            name = "a"

            def reset(self, task, camera):
                pass

            def act(self, percept):
                raise AssertionError("not reached")

        agent = Agent()
        for node, kw in (("runner=datagen", {"scorer": Sums(), "agents": {"a": agent},
                                             "splits": {"train": 1}, "sim": None,
                                             "agent_cycle": None}),
                         ("runner=demos", {"agents": {"a": agent}, "experts": ["a"],
                                           "sim": NS(camera=NS(max_depth=10.0))})):
            runner = make("runner", [node, "runner.num_shards=2"], detector=None, mapper=None,
                          output_dir=str(tmp_path / "d"), **kw)
            with pytest.raises(PoloError, match="shard 0 of 2"):
                runner.run()
    with ShardDir(tmp_path / "d", shard=0, num_shards=2):  # free again once left
        pass


# -- 6, 7, 13. the entry point: one line per error, one line at the end --------------------------
def test_entry_point_errors_are_one_line_and_a_run_ends_with_a_summary(tmp_path):
    ok = _cli(*FAST, "runner.episodes=1", "sim.backend=raycast", f"hydra.run.dir={tmp_path}/r",
              env={"MUJOCO_GL": "bogus"})  # the GL-free backend still works
    assert ok.returncode == 0, ok.stderr[-2000:]
    last = ok.stdout.strip().splitlines()[-1]
    assert last.startswith("random: 1 episode (val), success") and "summary.json" in last
    run = [*FAST, "runner.episodes=1"]
    cases = [  # (MUJOCO_GL, args, the key the one line must name)
        ("bogus", [*run, f"hydra.run.dir={tmp_path}/g"], "MUJOCO_GL"),
        ("egl", ["runner=table", f"hydra.run.dir={tmp_path}/tbl"], "runner.sweep_dir"),
        ("egl", [*run, "mapper.extent_x=1000", "mapper.extent_y=1000",
                 f"hydra.run.dir={tmp_path}/m"], "mapper.extent_x"),
        ("egl", [*run, "runner.shard=0.5", "runner.num_shards=2", f"hydra.run.dir={tmp_path}/s"],
         "runner.shard"),
        ("egl", [*run, "runner.split=test", "runner.episodes=500", f"hydra.run.dir={tmp_path}/t"],
         "runner.episodes"),
    ]
    for gl, args, key in cases:
        r = _cli(*args, env={"MUJOCO_GL": gl})
        err = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
        assert r.returncode == 2 and len(err) == 1 and key in err[0], (args, r.stderr[-1500:])
        assert "Traceback" not in r.stderr, args


# -- 7. full disk ---------------------------------------------------------------------------------
@pytest.mark.parametrize("code,says", [(errno.ENOSPC, "no space left on the device"),
                                       (errno.EROFS, "read-only file system")])
def test_full_or_read_only_disk_is_one_line_and_keeps_what_was_written(tmp_path, monkeypatch,
                                                                       code, says):
    run_dir = tmp_path / "run"
    _runner(run_dir, "runner.episodes=1").run()
    before = (run_dir / "episodes.jsonl").read_bytes()

    def fail(*_a, **_k):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr("polo.rundir.append_jsonl", fail)
    with pytest.raises(PoloError, match=says):
        _runner(run_dir, "runner.episodes=2").run()
    assert (run_dir / "episodes.jsonl").read_bytes() == before
    # a run dir that cannot even be created (read-only parent) is one line too
    monkeypatch.setattr("pathlib.Path.mkdir", fail)
    with pytest.raises(PoloError, match=says):
        _runner(tmp_path / "new", "runner.episodes=1").run()


# -- 8. sweeps: exit status, incomplete jobs, resumable default sweep dir ------------------------
def test_incomplete_runs_are_marked(tmp_path):
    s = tmp_path / "sweep"
    _job(s, "killed", [_ep(0)], {"runner": {"split": "test"}},
         requested=["test_e000", "test_e001", "test_e002"])
    runs = find_run_dirs(s)
    assert [r.path.name for r in incomplete_runs(runs)] == ["killed"]
    table = build_table(s)
    assert table.rows[0].status == "incomplete (1 of 3)"
    assert "incomplete (1 of 3)" in to_markdown(table)


def test_multirun_with_a_failed_job_exits_nonzero_and_repeating_it_resumes(tmp_path):
    args = ["-m", "agent=random", "runner.progress=false", "runner.split=val",
            "runner.episodes=1", "runner.max_steps=8,-1"]
    r = _cli(*args, cwd=tmp_path)
    assert r.returncode == 1, r.stderr[-2000:]
    [sweep] = list((tmp_path / "multirun").iterdir())
    assert sweep.name == sweep_name_of(args[1:])
    assert (sweep / "table.md").exists() and "1 failed job" in r.stdout + r.stderr
    ok = next(sweep.glob("*max_steps=8*")) / "episodes.jsonl"
    before = ok.read_bytes()
    r = _cli(*args, cwd=tmp_path)  # the same command: same sweep dir, nothing re-run
    assert r.returncode == 1 and ok.read_bytes() == before
    assert len(list((tmp_path / "multirun").iterdir())) == 1


# -- 9. counts are whole numbers, and no request is silently cut ----------------------------------
def test_counts_must_be_whole_numbers():
    assert check_int("k", 3) == 3 and check_int("k", 2.0) == 2
    for bad in (0.5, 1.5, True, "x", float("nan")):
        with pytest.raises(ConfigError, match="whole number"):
            check_int("k", bad)
    with pytest.raises(ConfigError, match="outside"):
        check_int("k", 0, 1)


def test_fractional_and_oversized_requests_are_refused(tmp_path):
    for over, key in ((["runner.shard=0.5", "runner.num_shards=2"], "runner.shard"),
                      (["runner.episodes=1.5"], "runner.episodes")):
        with pytest.raises(Exception, match=key):
            _runner(tmp_path / "x", *over)
    with pytest.raises(ConfigError, match="test split has 200 episodes"):
        _runner(tmp_path / "t", "runner.split=test", "runner.episodes=500").run()
    # val and train draw houses from their own seed ranges: a request beyond them stops at once
    with pytest.raises(ConfigError, match="runner.episodes: 900000 val episodes need more houses"):
        _runner(tmp_path / "v", "runner.episodes=900000").run()
    assert not (tmp_path / "v" / "episodes.jsonl").exists()


def test_building_many_houses_shows_progress(monkeypatch, capsys):
    from polo.sim import episodes
    from polo.testing import make_sim

    monkeypatch.setattr(episodes, "PROGRESS_HOUSES", 1)
    assert len(make_sim().episodes("val", 25)) == 25  # 3 new houses
    assert "building val houses" in capsys.readouterr().err


# -- 10. summary.json: strict JSON, and the same episodes as the table ----------------------------
def test_summary_keeps_strings_and_agrees_with_the_table(tmp_path):
    run_dir = tmp_path / "NaN_dir"
    _runner(run_dir, "runner.episodes=2").run()
    summary = _runner(run_dir, "runner.episodes=1").run()
    text = (run_dir / "summary.json").read_text()
    assert "NaN_dir" in text and "NaN" not in text.replace("NaN_dir", "")
    assert json.loads(text)["episodes"] == summary["episodes"] == 1
    [row] = build_table(tmp_path).rows
    assert len(row.episodes) == 1 and row.not_requested == 1 and row.status == "ok"


def test_config_hash_ignores_resumable_keys():
    a = {"agent": {"name": "x"}, "runner": {"episodes": 5, "progress": True}, "hydra": {"a": 1}}
    b = {"agent": {"name": "x"}, "runner": {"episodes": 9, "accept_code_change": True}}
    assert config_hash(a) == config_hash(b)
    assert config_hash(a) != config_hash({"agent": {"name": "y"}})


# -- 11. committed files carry no machine paths ---------------------------------------------------
def test_committed_files_hold_no_absolute_machine_paths():
    files = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True,
                           check=True).stdout.split()
    needles = [str(ROOT), "/root/", "/home/", "/work/"]
    offenders = []
    for name in files:
        p = ROOT / name
        if name.startswith("tests/") or p.suffix in (".png", ".gz", ".zip", ".pt", ".rrd"):
            continue
        try:
            text = p.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        offenders += [f"{name}: {n}" for n in needles if n in text]
        # the repository explains itself: no citations of a design document it does not hold
        offenders += [f"{name}: cites DESIGN" for _ in [0] if "DESIGN section" in text]
    assert not offenders, offenders[:10]
    import torch

    ck = torch.load(ROOT / "polo/assets/polonet/polonet.pt", map_location="cpu",
                    weights_only=True)
    blob = json.dumps({"info": ck.get("info"), "metrics": ck.get("metrics")}, default=str)
    assert not [n for n in needles if n in blob]
    assert not str(ck.get("code_version", "")).endswith("-dirty")


# -- 12. every start pose is one the agents can plan from -----------------------------------------
def test_every_val_and_test_start_has_clearance_and_room(tmp_path):
    from hydra.utils import instantiate

    sim = instantiate(compose_config([], tmp_path).sim)
    eps = sim.episodes("test") + sim.episodes("val", 100)
    assert len(eps) == 300
    for ep in eps:
        clearance = sim.start_clearance_of(ep)
        assert clearance >= sim.dataset.start_clearance - 1e-9, (ep.episode_id, clearance)
        st = sim.load_house(ep.house_seed)
        iy, ix = st.grid.world_to_cell(ep.start.x, ep.start.y)
        assert sim.start_cells(ep.house_seed)[int(iy), int(ix)], ep.episode_id
    # the episode that used to start 0.19 m from a wall
    [e] = [ep for ep in eps if ep.episode_id == "test_h10008_e000"]
    assert sim.start_clearance_of(e) >= 0.25
    assert np.isfinite(e.shortest_path) and e.shortest_path >= sim.dataset.min_start_distance


# -- records that cannot be counted -------------------------------------------------------------
@pytest.mark.parametrize("bad", ["null", "nan", "duplicate"])
def test_a_record_that_cannot_be_counted_is_refused_by_resume_and_table(bad, tmp_path):
    """A null or NaN number (JSON null, NaN) and a repeated episode: the resume stops with one
    line naming the file and the episode, and the table lists the run as failed instead of
    counting it one way while the summary counts it another; nothing is rewritten."""
    from polo.errors import DataFileError

    run_dir = tmp_path / "run"
    _runner(run_dir, "runner.episodes=2").run()
    lines = (run_dir / "episodes.jsonl").read_text().splitlines()
    first = json.loads(lines[0])
    if bad == "duplicate":
        lines.append(lines[0])
    else:
        lines[0] = json.dumps({**first, "success" if bad == "null" else "spl":
                               None if bad == "null" else float("nan")})
    (run_dir / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    before = (run_dir / "episodes.jsonl").read_bytes()
    with pytest.raises(DataFileError, match=first["episode_id"]) as e:
        _runner(run_dir, "runner.episodes=3").run()
    assert "\n" not in str(e.value) and "episodes.jsonl" in str(e.value)
    assert (run_dir / "episodes.jsonl").read_bytes() == before
    table = build_table(tmp_path)
    assert not table.rows and len(table.failed) == 1


def test_a_swapped_scorer_is_labelled_even_alone(tmp_path):
    """``agent=polo_r scorer@agent.scorer=polonet`` is not POLo-R: its row says which scorer."""
    cfg = _cfg()
    cfg["agent"]["scorer"] = {"_target_": "polo.learning.scorer.PoloNetScorer"}
    _job(tmp_path / "a", "swapped", [_ep(0)], cfg)
    [row] = build_table(tmp_path / "a").rows
    assert row.label == "scorer=PoloNetScorer"
    cfg["agent"]["scorer"] = {"_target_": "polo.scoring.PoloScorer"}  # its own: no label
    _job(tmp_path / "b", "own", [_ep(0)], cfg)
    assert build_table(tmp_path / "b").rows[0].label == ""
