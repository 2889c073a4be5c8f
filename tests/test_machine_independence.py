"""Results depend on config, code and files, not on the machine: precision, threads, provenance,
rows of another precision kept apart, and the record check (polo.verify)."""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "egl")

from polo.errors import ConfigError  # noqa: E402
from polo.results import read_jsonl, read_records, write_records  # noqa: E402
from polo.testing import compose_config, make  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TIMINGS = ("wall_time_s", "reset_time_s", "steps_per_s", "finished_at")


def _episode(agent: str, tmp_path, extra=(), steps: int = 40) -> dict:
    from hydra.utils import instantiate

    from polo.episode import run_episode

    cfg = compose_config([f"agent={agent}", "detector=detic_like", *extra], tmp_path)
    sim = instantiate(cfg.sim)
    r = run_episode(sim=sim, detector=instantiate(cfg.detector), mapper=instantiate(cfg.mapper),
                    agent=instantiate(cfg.agent), episode=sim.episodes("val", 1)[0],
                    max_steps=steps, checked_distance=cfg.runner.checked_distance)
    return {k: v for k, v in r.items() if k not in TIMINGS}


# -- precision ---------------------------------------------------------------------------------
def test_the_default_polonet_decides_in_fp32_whatever_the_cpu(monkeypatch):
    from polo.learning import precision

    for native in (True, False):
        monkeypatch.setattr(precision, "bf16_supported", lambda device="cpu", n=native: n)
        scorer = make("agent.scorer", ["agent=polonet"])
        assert scorer.precision == "fp32"
        # training keeps bf16 where the CPU has it: its default is auto
        assert precision.lightning_precision("auto") == ("bf16-mixed" if native else "32-true")


# -- threads -----------------------------------------------------------------------------------
@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_an_episode_does_not_depend_on_numba_or_torch_threads(tmp_path):
    before_numba, before_torch = numba.get_num_threads(), torch.get_num_threads()
    try:
        numba.set_num_threads(2)
        ref = _episode("polonet", tmp_path, ["agent.scorer.num_threads=1"])
        numba.set_num_threads(1)
        assert _episode("polonet", tmp_path, ["agent.scorer.num_threads=1"]) == ref
        numba.set_num_threads(2)
        assert _episode("polonet", tmp_path, ["agent.scorer.num_threads=2"]) == ref
    finally:
        numba.set_num_threads(before_numba)
        torch.set_num_threads(before_torch)


def test_the_raycast_backend_does_not_depend_on_its_thread_count(tmp_path):
    one = _episode("polo_r", tmp_path, ["sim.backend=raycast", "sim.raycast_threads=1"], 20)
    two = _episode("polo_r", tmp_path, ["sim.backend=raycast", "sim.raycast_threads=2"], 20)
    assert one == two


def test_the_rl_agent_sets_its_torch_threads():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        make("agent", ["agent=rl"])
        assert torch.get_num_threads() == 1  # agent.num_threads: 1 by default
        with pytest.raises(ConfigError, match="agent.num_threads"):
            make("agent", ["agent=rl"], num_threads=0)
    finally:
        torch.set_num_threads(before)


# -- provenance ---------------------------------------------------------------------------------
def test_records_and_summaries_carry_the_runtime(tmp_path):
    r = subprocess.run([sys.executable, "run.py", "agent=random", "runner.episodes=1",
                        "runner.max_steps=5", f"hydra.run.dir={tmp_path}"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    rec = read_jsonl(tmp_path / "episodes.jsonl")[0][0]
    rt = rec["runtime"]
    assert rt["precision"] == "fp32" and rt["torch_threads"] >= 1 and rt["numba_threads"] >= 1
    assert set(rt["cpu"]) == {"model", "llvm_target", "flags"}
    assert {"torch", "numba", "numpy", "mujoco"} <= set(rt["versions"])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runtime"] == rt and summary["runtimes"] == [rt]


def test_rows_of_another_precision_never_merge(tmp_path):
    from polo.metrics.report import to_markdown
    from polo.metrics.table import build_table
    from polo.results import append_jsonl

    def rec(i, prec):
        return {"episode_id": f"test_e{i:03d}", "split": "test", "agent": "polonet", "beta": 5.0,
                "detector": "detic_like", "success": 1.0, "spl": 0.5, "e_d": 2.0, "cp_d": 0.1,
                "path_length": 10.0, "steps": 3, "explored_curve": [1.0, 2.0, 3.0],
                "checked_curve": [0.1, 0.2, 0.3], "runtime": {"precision": prec}}

    sweep = tmp_path / "sweep"
    for name, prec, ids in (("+row=polonet_b5,runner.shard=0", "fp32", (0, 1)),
                            ("+row=polonet_b5,runner.shard=1", "bf16", (2, 3))):
        (sweep / name).mkdir(parents=True)
        for i in ids:
            append_jsonl(sweep / name / "episodes.jsonl", rec(i, prec))
    table = build_table(sweep)
    assert sorted((r.label, len(r.episodes)) for r in table.rows) == [
        ("precision=bf16", 2), ("precision=fp32", 2)]
    assert "precision=bf16" in to_markdown(table)
    # a bf16 row alone is still marked (fp32 rows are the ones every CPU reproduces)
    (sweep / "+row=polonet_b5,runner.shard=0" / "episodes.jsonl").unlink()
    (only,) = build_table(sweep).rows
    assert only.label == "precision=bf16"


# -- the record check ---------------------------------------------------------------------------
def _publish_row(tmp_path: Path, row: str, extra: list[str]) -> Path:
    """A row archive as the sweep would publish it, made through polo.verify's own composition
    (so the test needs no sweep), 2 episodes of ``extra``'s length."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from polo.verify import compose_row

    run_dir = tmp_path / "run"
    cfg = compose_row(row, ["experiment=paper_table"], ["runner.episodes=2",
                      "runner.seed_records=null", "runner.progress=false", *extra], run_dir)
    main = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    runner = instantiate(cfg.runner, _convert_="partial")
    runner.config = OmegaConf.to_container(main, resolve=True)
    runner.run()
    out = tmp_path / "results" / f"episodes_{row}.jsonl.gz"
    out.parent.mkdir()
    write_records(out, read_jsonl(run_dir / "episodes.jsonl")[0])
    return out


def test_the_record_check_reproduces_a_row_and_names_what_differs(tmp_path):
    from polo.verify import check_archive

    extra = ["runner.max_steps=15"]
    archive = _publish_row(tmp_path, "fbe", extra)
    ok = check_archive(archive, 2, extra=extra)
    assert ok.ok and ok.checked == 2 and ok.line().startswith("fbe: reproduced 2 of 2")
    # one field of one archived episode changed: that episode and field are named
    recs = read_records(archive)
    recs[1]["explored_area"] += 0.5
    recs[1]["explored_curve"][7] += 0.5
    write_records(archive, recs)
    bad = check_archive(archive, 2, extra=extra)
    assert not bad.ok and list(bad.differing) == [recs[1]["episode_id"]]
    assert "explored_area" in bad.line() and "explored_curve from step 7" in bad.line()
    # another config than the archive's is not run at all
    other = check_archive(archive, 2, extra=[*extra, "agent.goal_reached=0.31"])
    assert not other.ok and "config changed" in other.line()


def test_verify_records_script_exits_by_its_verdict(tmp_path):
    script = [sys.executable, str(ROOT / "scripts" / "verify_records.py")]
    archive = _publish_row(tmp_path, "random", ["runner.max_steps=10"])
    results = archive.parent

    def run(*args):
        return subprocess.run([*script, str(results), *args], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)

    # the archive was made with 10 steps; the row's config (1250) is not the archive's
    r = run("--episodes", "1")
    assert r.returncode == 1 and "random: NOT CHECKED: the row's config changed" in r.stdout
    assert r.stdout.strip().endswith("0 of 1 rows reproduced")
    r = run("--episodes", "0")
    assert r.returncode == 2 and "--episodes" in r.stderr
    r = run("--rows", "nope")
    assert r.returncode == 2 and "no archive for row(s) nope" in r.stderr
    (results / "episodes_x.jsonl.gz").write_bytes(gzip.compress(b"not json\n"))
    r = run("--rows", "x")
    assert r.returncode != 0 and "Traceback" not in r.stderr


def test_options_at_their_neutral_value_are_not_part_of_a_runs_identity(tmp_path):
    from omegaconf import OmegaConf

    from polo.provenance import NEUTRAL_KEYS, config_hash, strip_config

    cfg = OmegaConf.to_container(compose_config(["agent=polo_r", "protocol=v1"], tmp_path),
                                 resolve=True)  # v1: every option at its neutral value
    cfg.pop("hydra")
    older = strip_config(cfg)  # as a config written before the options existed
    assert "block_stalled_passage" not in older["agent"]
    assert "checked_for_good" not in older["mapper"]
    assert config_hash(cfg) == config_hash(older)
    for key in NEUTRAL_KEYS:
        node = cfg
        *parents, leaf = key.split(".")
        for p in parents:
            node = node[p]
        if leaf not in node:  # another agent's option (POLo-2D's scorer: tests/test_scoring.py)
            assert key in ("agent.scorer.floor_is_obstacle", "agent.scorer.column_prob"), key
            continue
        before = node[leaf]
        node[leaf] = "on" if before in (None, False, "none") else None
        assert config_hash(cfg) != config_hash(older), key
        node[leaf] = before


def test_committed_rows_still_have_their_configs_hash():
    """Options added at their neutral values leave the published rows' identity alone."""
    from omegaconf import OmegaConf

    from polo.provenance import unsharded_config_hash
    from polo.verify import compose_row

    for row in ("fbe", "polo_r", "max_coverage"):
        cfg = compose_row(row, ["experiment=paper_table", "protocol=v1"], [], Path("/tmp/unused"))
        main = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
        mine = unsharded_config_hash(OmegaConf.to_container(main, resolve=True))
        archive = ROOT / "docs" / "results" / "test200_v1" / f"episodes_{row}.jsonl.gz"
        theirs = {r["config_hash"] for r in read_records(archive)}
        assert theirs == {mine}, row
