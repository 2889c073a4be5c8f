"""A run's identity beyond config and code: the files it loads (POLoNet checkpoint, RL policy),
the numeric packages' versions, the render backend and the effective precision. A change of any
of them is refused on resume like a code change, and the table names a row that mixes them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from polo import provenance
from polo.errors import ConfigError
from polo.metrics.report import to_csv, to_markdown
from polo.metrics.table import build_table
from polo.testing import eval_runner, make, run_records

FAST = ["runner.max_steps=6", "runner.progress=false", "runner.split=val"]


def _runner(run_dir: Path, *overrides):
    return eval_runner(run_dir, [*FAST, *overrides])


def _records(run_dir: Path) -> list[dict]:
    return run_records(run_dir)


def _checkpoint(path: Path, seed: int) -> Path:
    from polo.learning.checkpoint import save_checkpoint

    torch.manual_seed(seed)
    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    return save_checkpoint(path, net=net, model_kwargs=net.config, label_scale=[1.0, 1.0])


def test_an_overwritten_checkpoint_is_refused_on_resume_and_named_by_the_table(tmp_path):
    ckpt = _checkpoint(tmp_path / "net.pt", seed=0)
    run_dir = tmp_path / "sweep" / "run"
    net = ["agent=polonet", f"agent.scorer.checkpoint={ckpt}", "agent.scorer.num_threads=null"]
    _runner(run_dir, *net, "runner.episodes=1").run()
    [rec] = _records(run_dir)
    first = rec["inputs"]["files"]["scorer.checkpoint"]
    assert first == provenance.file_digest(ckpt.read_bytes())
    assert rec["inputs"]["versions"] == provenance.package_versions()
    _checkpoint(ckpt, seed=1)  # retrained into the same path
    with pytest.raises(ConfigError, match=f"scorer.checkpoint {first} -> ") as e:
        _runner(run_dir, *net, "runner.episodes=2").run()
    assert "\n" not in str(e.value) and "accept_code_change" in str(e.value)
    assert len(_records(run_dir)) == 1  # nothing written, nothing lost
    summary = _runner(run_dir, *net, "runner.episodes=2", "runner.accept_code_change=true").run()
    assert summary["episodes"] == 2
    # the table refuses the mixed row unless asked, and then says what it mixes
    with pytest.raises(ConfigError, match="different inputs.*scorer.checkpoint"):
        build_table(tmp_path / "sweep")
    table = build_table(tmp_path / "sweep", accept_code_change=True)
    [row] = table.rows
    assert any(c.startswith(f"scorer.checkpoint {first} -> ") for c in row.input_changes)
    md = to_markdown(table)
    assert "Rows that mix code or inputs" in md and f"scorer.checkpoint {first}" in md
    assert f"scorer.checkpoint {first}" in to_csv(table)


def test_package_versions_render_backend_and_legacy_records_count(tmp_path, monkeypatch):
    run_dir = tmp_path / "run"
    _runner(run_dir, "agent=random", "runner.episodes=1").run()
    rec = _records(run_dir)[0]
    assert rec["inputs"]["render"] == provenance.run_inputs(None)["render"]
    assert rec["inputs"]["precision"] == "fp32" and rec["inputs"]["files"] == {}
    real = provenance.package_versions()
    monkeypatch.setattr(provenance, "package_versions", lambda: {**real, "mujoco": "0.0.1"})
    with pytest.raises(ConfigError, match=f"mujoco {real['mujoco']} -> 0.0.1"):
        _runner(run_dir, "agent=random", "runner.episodes=2").run()
    monkeypatch.setattr(provenance, "package_versions", lambda: real)
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    with pytest.raises(ConfigError, match="MUJOCO_GL .* -> osmesa"):
        _runner(run_dir, "agent=random", "runner.episodes=2").run()
    monkeypatch.undo()
    assert len(_records(run_dir)) == 1
    # a record written before inputs were recorded compares on what its runtime holds
    legacy = {k: v for k, v in rec.items() if k != "inputs"}
    legacy["runtime"] = {**rec["runtime"], "versions": {**real, "numba": "0.1"}}
    (run_dir / "episodes.jsonl").write_text(json.dumps(legacy) + "\n")
    with pytest.raises(ConfigError, match=f"numba 0.1 -> {real['numba']}"):
        _runner(run_dir, "agent=random", "runner.episodes=2").run()
    legacy["runtime"]["versions"] = real
    (run_dir / "episodes.jsonl").write_text(json.dumps(legacy) + "\n")
    assert _runner(run_dir, "agent=random", "runner.episodes=2").run()["episodes"] == 2


def test_the_rl_agent_names_the_digest_of_the_policy_it_loaded():
    from polo.rl.policy import DEFAULT_POLICY

    agent = make("agent", ["agent=rl"])
    assert agent.loaded_files == {
        "agent.policy_path": provenance.file_digest(Path(DEFAULT_POLICY).read_bytes())}
    assert provenance.loaded_files(agent) == agent.loaded_files


def test_input_changes_compare_only_what_both_recorded():
    new = {"files": {"scorer.checkpoint": "a"}, "versions": {"torch": "2"}, "render": "egl",
           "precision": "fp32"}
    assert provenance.input_changes(new, new) == []
    assert provenance.input_changes({"precision": "fp32", "versions": {"torch": "2"}}, new) == []
    assert provenance.input_changes({**new, "precision": "bf16"}, new) == ["precision bf16 -> fp32"]
    assert provenance.input_changes({**new, "files": {}}, new) == ["scorer.checkpoint added"]
