"""runner=table on synthetic sweep dirs: shard merge, dedupe, CIs, failed jobs, paper numbers,
curves; the table configs (rows, experiments, launchers) compose."""

import csv
import io
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import instantiate
from omegaconf import OmegaConf
from scipy import stats

from polo.config import register_resolvers
from polo.errors import ConfigError
from polo.metrics.report import to_csv, to_markdown
from polo.metrics.table import build_table, detector_gaps
from polo.results import append_jsonl
from polo.testing import make

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
register_resolvers()


def _ep(i, agent="fbe", beta=None, detector="detic_like", success=1.0, curve=(1.0, 2.0, 3.0)):
    return {"episode_id": f"test_e{i:03d}", "split": "test", "agent": agent, "beta": beta,
            "detector": detector, "success": success, "spl": 0.5 * success, "e_d": 2.0 + i,
            "cp_d": 0.1, "path_length": 10.0, "steps": len(curve),
            "explored_curve": list(curve), "checked_curve": [c / 10 for c in curve],
            "code_version": "0.1.0+test"}


def _run_dir(root: Path, name: str, records) -> Path:
    d = root / name
    d.mkdir(parents=True)
    for r in records:
        append_jsonl(d / "episodes.jsonl", r)
    return d


@pytest.fixture
def sweep(tmp_path):
    s = tmp_path / "sweep"
    # one row in two shards, episode 2 written by both (a re-run shard): counted once
    _run_dir(s, "+row=fbe,runner.shard=0", [_ep(0, success=1.0), _ep(2, success=0.0)])
    _run_dir(s, "+row=fbe,runner.shard=1", [_ep(1, success=1.0), _ep(3, success=0.0),
                                             _ep(2, success=0.0)])
    # ground-truth perception of the same agent
    _run_dir(s, "+row=fbe_gt", [_ep(i, detector="gt") for i in range(3)])
    # POLoNet beta=5 with a crash mid-write (corrupt trailing line)
    d = _run_dir(s, "+row=polonet_b5", [_ep(0, "polonet", 5.0, curve=(1.0, 2.0)),
                                         _ep(1, "polonet", 5.0, curve=(2.0, 4.0, 6.0, 8.0))])
    with open(d / "episodes.jsonl", "a") as f:
        f.write('{"episode_id": "test_e002", "succ')
    # a failed job without any episode
    f = s / "+row=polonet_b1"
    f.mkdir()
    (f / "error.txt").write_text("Traceback ...\nCheckpointError: polonet.pt not found\n")
    return s


def test_shards_merge_and_duplicates_count_once(sweep):
    table = build_table(sweep)
    row = table.row("fbe", None, "detic_like")
    assert len(row.episodes) == 4 and row.duplicates == 1 and len(row.run_dirs) == 2
    assert sorted(e["episode_id"] for e in row.episodes) == [f"test_e{i:03d}" for i in range(4)]
    assert len(table.rows) == 3  # fbe, fbe gt, polonet b5 (the failed job has no episodes)


def test_mean_and_ci95_are_student_t(sweep):
    row = build_table(sweep).row("fbe", None, "detic_like")
    m, h = row.metric("success", 100.0)
    x = np.array([1.0, 0.0, 1.0, 0.0])
    assert m == pytest.approx(50.0)
    assert h == pytest.approx(100 * stats.t.ppf(0.975, 3) * x.std(ddof=1) / 2)
    csv_rows = list(csv.DictReader(io.StringIO(to_csv(build_table(sweep)))))
    fbe = next(r for r in csv_rows if r["agent"] == "fbe" and r["detector"] == "detic_like")
    assert float(fbe["success_mean"]) == pytest.approx(50.0)
    assert float(fbe["success_ci95"]) == pytest.approx(h, rel=1e-5)
    assert fbe["episodes"] == "4" and fbe["paper_success"] == "n/a"


def test_curves_hold_last_value(sweep):
    row = build_table(sweep).row("polonet", 5, "detic_like")
    assert row.curve("explored_curve").tolist() == [1.5, 3.0, 4.0, 5.0]


def test_failed_and_corrupt_are_listed(sweep):
    table = build_table(sweep)
    assert [r.path.name for r in table.failed] == ["+row=polonet_b1"]
    assert [r.corrupt_lines for r in table.corrupt] == [[3]]
    md = to_markdown(table)
    assert "## Failed jobs" in md and "+row=polonet_b1" in md and "CheckpointError" in md
    assert "## Corrupt lines" in md and "line(s) 3" in md
    rows = list(csv.DictReader(io.StringIO(to_csv(table))))
    assert any(r["status"] == "failed" and "+row=polonet_b1" in r["run_dirs"] for r in rows)


def test_detector_gap(sweep):
    gaps = detector_gaps(build_table(sweep))
    assert len(gaps) == 1
    assert gaps[0]["agent"] == "fbe" and gaps[0]["success_gap"] == pytest.approx(50.0)


def test_runner_writes_files_with_paper_numbers(sweep, tmp_path):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["runner=table",
                                                       f"runner.sweep_dir={sweep}"])
    out = instantiate(cfg.runner, _convert_="partial").run()
    assert out["rows"] == 3 and len(out["failed"]) == 1
    md = (sweep / "table.md").read_text()
    # POLoNet beta=5 with DETIC: the paper's 20.31% beside ours; FBE's unknown gt numbers: n/a
    line = next(ln for ln in md.splitlines() if ln.startswith("| POLoNet"))
    assert "| 20.31 |" in line and "| 0.083 |" in line
    line = next(ln for ln in md.splitlines() if ln.startswith("| FBE | - | gt"))
    assert [c.strip() for c in line.strip("|").split("|")][6::2] == ["n/a"] * 4  # paper columns
    assert "| FBE |" in md and "Ground-truth vs noisy perception" in md
    png = (sweep / "curves.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert json.loads((sweep / "detector_gap.json").read_text())[0]["agent"] == "fbe"


def test_bad_sweep_dir_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"runner.sweep_dir: .*does not exist"):
        make("runner", ["runner=table"], sweep_dir=str(tmp_path / "nope"))
    with pytest.raises(ConfigError, match="runner.sweep_dir"):
        make("runner", ["runner=table"], sweep_dir="???")


def test_empty_sweep_gives_empty_table(tmp_path):
    make("runner", ["runner=table"], sweep_dir=str(tmp_path)).run()
    assert (tmp_path / "table.md").exists() and (tmp_path / "curves.png").exists()


# -- configs -------------------------------------------------------------------------------------
def _compose(overrides):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=overrides, return_hydra_config=True)


ROWS = {  # row -> (agent name, beta, detector)
    "rl": ("rl", None, "detic_like"), "fbe": ("fbe", None, "detic_like"),
    "max_coverage": ("max_coverage", 5.0, "detic_like"),
    "max_prob": ("max_prob", 5.0, "detic_like"), "polo_2d": ("polo_2d", 5.0, "detic_like"),
    "polo_r": ("polo_r", 5.0, "detic_like"), "polonet_b1": ("polonet", 1.0, "detic_like"),
    "polonet_b3": ("polonet", 3.0, "detic_like"), "polonet_b5": ("polonet", 5.0, "detic_like"),
    "polo_exact": ("polo_exact", 5.0, "detic_like"), "fbe_gt": ("fbe", None, "gt"),
    "polonet_b5_gt": ("polonet", 5.0, "gt"),
}


def test_paper_table_experiment_lists_every_row():
    cfg = _compose(["experiment=paper_table"])
    assert str(cfg.hydra.mode).endswith("MULTIRUN")
    assert cfg.hydra.sweep.dir == "multirun/paper_table"
    rows = cfg.hydra.sweeper.params["+row"].split(",")
    assert sorted(rows) == sorted(ROWS)
    assert cfg.runner.split == "test" and cfg.runner.episodes == 200
    quick = _compose(["experiment=paper_table_quick"])
    assert quick.hydra.sweeper.params["+row"] == cfg.hydra.sweeper.params["+row"]
    assert quick.hydra.sweep.dir == "multirun/paper_table_quick" and quick.runner.episodes < 10


@pytest.mark.parametrize("row", sorted(ROWS))
def test_row_sets_agent_beta_detector(row):
    cfg = _compose(["experiment=paper_table", f"+row={row}"])
    agent, beta, detector = ROWS[row]
    assert cfg.agent.name == agent
    assert OmegaConf.select(cfg, "agent.beta") == beta
    assert cfg.hydra.runtime.choices.detector == detector


@pytest.mark.parametrize("launcher", ["slurm", "slurm_local", "local", "joblib", "submitit_local"])
def test_launchers_compose(launcher):
    cfg = _compose([f"hydra/launcher={launcher}"])
    assert "_target_" in cfg.hydra.launcher
    if launcher == "slurm":
        assert cfg.hydra.launcher.cpus_per_task == 2 and "partition" in cfg.hydra.launcher
    assert cfg.hydra.callbacks.table._target_ == "runners.callbacks.TableCallback"


def test_no_nan_in_table(sweep):
    md = to_markdown(build_table(sweep))
    assert not re.search(r"\bnan\b", md, flags=re.IGNORECASE), md


def test_error_of_an_attempt_that_a_rerun_completed_is_not_a_failure(sweep):
    d = sweep / "+row=fbe_gt"
    (d / "error.txt").write_text("KeyboardInterrupt\n")
    os.utime(d / "error.txt", (1, 1))
    (d / "summary.json").write_text("{}")  # written when the re-run finished
    assert "+row=fbe_gt" not in [r.path.name for r in build_table(sweep).failed]


def test_callback_writes_table_with_paper_numbers(sweep, tmp_path):
    from runners.callbacks import TableCallback

    def cfg(d):
        return OmegaConf.create({"hydra": {"sweep": {"dir": str(d)}, "runtime": {
            "config_sources": [{"path": str(CONF), "schema": "file", "provider": "main"}]}}})

    TableCallback().on_multirun_end(cfg(sweep))
    assert "20.3" in (sweep / "table.md").read_text()
    empty = tmp_path / "datagen_sweep"  # a sweep without episode results gets no table
    empty.mkdir()
    TableCallback().on_multirun_end(cfg(empty))
    assert not (empty / "table.md").exists()


def test_callback_follows_the_sweeps_accept_code_change(tmp_path, caplog):
    """A sweep run with runner.accept_code_change=true (rows resumed from records of older code)
    gets its table at the end; without it the callback says how to build it."""
    from runners.callbacks import TableCallback

    s = tmp_path / "sweep"
    _run_dir(s, "agent=fbe", [{**_ep(i, "fbe", None), "code_hash": f"c{i % 2}"}
                              for i in range(4)])

    def cfg(accept):
        return OmegaConf.create({"hydra": {"sweep": {"dir": str(s)}},
                                 "runner": {"accept_code_change": accept}})

    from polo.sweep_jobs import sweep_exit_code

    with caplog.at_level("ERROR"):
        TableCallback(paper=None, plot=False).on_multirun_end(cfg(False))
    assert not (s / "table.md").exists()
    assert "mix" in caplog.text and "runner.accept_code_change=true" in caplog.text
    assert sweep_exit_code() == 1  # a sweep whose table failed does not exit 0
    TableCallback(paper=None, plot=False).on_multirun_end(cfg(True))
    assert "| 4 |" in (s / "table.md").read_text()
    assert sweep_exit_code() == 0


def test_agents_that_ignore_beta_show_no_beta(tmp_path):
    """A row's beta comes from the records' ``uses_beta`` (the agent's own); records written
    before it was recorded fall back to the table config's legacy list."""
    s = tmp_path / "sweep"
    _run_dir(s, "agent=max_coverage", [{**_ep(i, "max_coverage", 5.0), "uses_beta": False}
                                       for i in range(2)])
    _run_dir(s, "agent=polo_r", [{**_ep(i, "polo_r", 5.0), "uses_beta": True} for i in range(2)])
    _run_dir(s, "agent=max_prob", [_ep(i, "max_prob", 5.0) for i in range(2)])  # legacy records
    table = build_table(s, legacy_beta_free=["max_prob"])
    assert table.row("max_coverage", None, "detic_like") is not None
    assert table.row("polo_r", 5.0, "detic_like") is not None  # POLo keeps its beta
    assert table.row("max_prob", None, "detic_like") is not None
    assert build_table(s).row("max_prob", 5.0, "detic_like") is not None  # no legacy list
    md = to_markdown(table, {"names": {"max_coverage": "Max Coverage"}})
    assert re.search(r"\| Max Coverage \| - \|", md)
    paper = OmegaConf.to_container(OmegaConf.load(CONF / "table" / "paper.yaml"))
    assert {"max_coverage", "max_prob"} <= set(paper["legacy_beta_free"])


def test_every_agent_says_whether_it_uses_beta():
    """The class decides (ScorerAgent asks its scorer); an eval run refuses an agent without it."""
    from polo.testing import make

    expect = {"fbe": False, "max_coverage": False, "max_prob": False, "random": False,
              "rl": False, "oracle": False, "polo_2d": True, "polo_r": True, "polo_exact": True,
              "polonet": True}
    got = {a: make("agent", [f"agent={a}"]).uses_beta for a in expect}
    assert got == expect
    paper = OmegaConf.to_container(OmegaConf.load(CONF / "table" / "paper.yaml"))
    assert set(paper["legacy_beta_free"]) == {a for a, v in expect.items() if not v}


def test_paired_differences_against_polonet_beta5(sweep):
    from polo.metrics.table import paired_rows

    table = build_table(sweep)
    pairs = paired_rows(table)
    assert pairs and all(a.agent == "polonet" and a.beta == 5.0 for a, _, _ in pairs)
    fbe = next(d for _, b, d in pairs if b.agent == "fbe" and b.detector == "detic_like")
    # common episodes e000 (fbe 1, polonet 1) and e001 (fbe 1, polonet 1)
    assert fbe.n == 2 and fbe.diff == 0 and fbe.p_mcnemar == 1.0
    md = to_markdown(table)
    assert "## Paired differences in success" in md and "McNemar" in md


def test_committed_compressed_records_rebuild_the_table(tmp_path):
    import gzip

    pub = tmp_path / "published"
    pub.mkdir()
    for name, agent, beta in (("episodes_fbe", "fbe", None), ("episodes_polonet_b5", "polonet",
                                                                5.0)):
        with gzip.open(pub / f"{name}.jsonl.gz", "wt") as f:
            for i in range(3):
                f.write(json.dumps(_ep(i, agent, beta, success=float(i != 1))) + "\n")
    table = build_table(pub)
    assert sorted((r.agent, len(r.episodes)) for r in table.rows) == [("fbe", 3), ("polonet", 3)]
    (pub / "episodes_bad.jsonl.gz").write_bytes(b"not gzip")
    assert [r.path.name for r in build_table(pub).failed] == ["episodes_bad"]


def test_authors_aggregates_wilson_and_ratio_of_sums(tmp_path):
    s = tmp_path / "s"
    recs = [{**_ep(0), "success": 1.0, "explored_area": 10.0, "checked_area": 1.0,
             "path_length": 10.0},
            {**_ep(1), "success": 0.0, "explored_area": 6.0, "checked_area": 0.0,
             "path_length": 0.5}]  # a 0.5 m episode: per-episode E/D 12, ratio of sums ~1.52
    _run_dir(s, "fbe", recs)
    [row] = build_table(s).rows
    assert row.ratio("explored_area") == pytest.approx(16.0 / 10.5)
    md = to_markdown(build_table(s))
    assert "## Aggregated as the paper's authors do, beside the paper" in md
    assert "50.0 [9.5, 90.5]" in md and "| 1.52 |" in md
