"""``logger=wandb``: offline runs stay inside the run dir and hold what was logged."""

from __future__ import annotations

import json
import struct
import time
from pathlib import Path

import pytest
from hydra.utils import instantiate

from polo.errors import ConfigError
from polo.loggers import WandbLogger, lightning_logger
from polo.testing import compose_config, config_node, make


def wandb(**kw) -> WandbLogger:
    """The logger of ``logger=wandb`` with ``kw`` replaced."""
    return make("logger", ["logger=wandb"], **kw)


def lightning_wandb(output_dir: str, **kw):
    """``lightning_logger`` with the ``logger=wandb`` settings the train runner passes."""
    node = config_node("logger", ["logger=wandb"])
    keys = ("project", "mode", "tags", "silent", "system_stats")
    return lightning_logger(output_dir, **{**{k: node[k] for k in keys}, **kw})


def _records(path: Path):
    """Records of a ``.wandb`` transaction log: a 7-byte W&B header, then LevelDB-log framing
    (32 KiB blocks; per fragment crc32c u32, length u16, type u8: 1 full, 2 first, 3 middle,
    4 last) around serialised ``wandb_internal_pb2.Record`` messages."""
    from wandb.proto import wandb_internal_pb2 as pb

    raw = path.read_bytes()
    assert raw[:4] == b":W&B"
    pos, block, buf = 7, 32768, b""
    while pos + 7 <= len(raw):
        left = block - pos % block
        if left < 7:
            pos += left
            continue
        _crc, n, kind = struct.unpack("<IHB", raw[pos : pos + 7])
        if kind == 0:  # block padding
            pos += left
            continue
        data, pos = raw[pos + 7 : pos + 7 + n], pos + 7 + n
        buf = data if kind in (1, 2) else buf + data
        if kind in (1, 4):
            rec = pb.Record()
            rec.ParseFromString(buf)
            yield rec


def _read_run(run_dir: Path, timeout: float = 20.0) -> dict:
    """History, config and exit code of a finished offline run. wandb-core writes the log
    asynchronously (``finish`` may return before the file holds the exit record): poll for it."""
    deadline = time.monotonic() + timeout
    while True:
        run = _parse_run(run_dir)
        if run["exit_code"] is not None or time.monotonic() > deadline:
            return run
        time.sleep(0.1)


def _parse_run(run_dir: Path) -> dict:
    (log_file,) = run_dir.glob("run-*.wandb")
    history, config, exit_code = [], {}, None
    for rec in _records(log_file):
        kind = rec.WhichOneof("record_type")
        if kind == "history":
            history.append({i.key or "/".join(i.nested_key): json.loads(i.value_json)
                            for i in rec.history.item})
        elif kind == "run":
            config = {i.key: json.loads(i.value_json) for i in rec.run.config.update}
        elif kind == "exit":
            exit_code = rec.exit.exit_code
    return {"history": history, "config": config, "exit_code": exit_code}


def test_offline_run_lives_in_the_output_dir(tmp_path):
    lg = wandb(project="polo-test")
    lg.start(name="job", config={"agent": {"beta": 3}}, output_dir=str(tmp_path), group="oracle")
    run_dir = Path(lg.run_dir)
    lg.log({"episode/success": 1.0, "episode/spl": 0.5}, step=1)
    lg.log({"episode/success": 0.0, "episode/spl": float("nan")}, step=2)
    lg.log_table("episodes", [{"episode_id": "a", "success": 1.0, "curve": [1, 2]},
                              {"episode_id": "b", "success": 0.0}])
    lg.finish(0)
    assert run_dir.parent == tmp_path / "wandb" and run_dir.name.startswith("offline-run-")
    run = _read_run(run_dir)
    steps = {h["_step"]: h for h in run["history"]}
    assert steps[1]["episode/success"] == 1 and steps[1]["episode/spl"] == 0.5
    assert steps[2]["episode/spl"] is None  # NaN is kept as missing
    assert run["config"]["agent"] == {"beta": 3}
    assert run["exit_code"] == 0
    (table,) = (run_dir / "files" / "media" / "table").glob("episodes_*.table.json")
    t = json.loads(table.read_text())
    assert t["columns"] == ["episode_id", "success", "curve"] and len(t["data"]) == 2


def test_failed_job_still_closes_its_run(tmp_path):
    lg = wandb()
    lg.start(name="bad", config={}, output_dir=str(tmp_path))
    run_dir = Path(lg.run_dir)
    lg.log({"x": 1.0}, step=0)
    lg.finish(exit_code=1)
    assert _read_run(run_dir)["exit_code"] == 1
    lg.finish(0)  # closing twice is harmless


def test_bad_mode_names_the_key(tmp_path):
    with pytest.raises(ConfigError, match="logger.mode"):
        wandb(mode="cloud")
    with pytest.raises(ConfigError, match="logger.mode"):
        lightning_wandb(str(tmp_path), mode="cloud")


def _compose(overrides, tmp_path):
    return compose_config(overrides, tmp_path)


def test_logger_from_config(tmp_path):
    assert instantiate(_compose(["logger=none"], tmp_path).logger) is None
    lg = instantiate(_compose(["logger=wandb", "logger.project=p"], tmp_path).logger)
    assert isinstance(lg, WandbLogger) and (lg.mode, lg.project) == ("offline", "p")


def test_lightning_logger_is_offline_inside_the_output_dir(tmp_path):
    lg = lightning_wandb(str(tmp_path), name="train")
    lg.log_metrics({"train/loss": 0.25}, step=3)
    run_dir = Path(lg.experiment.dir).parent
    lg.experiment.finish()
    assert run_dir.parent == tmp_path / "wandb" and run_dir.name.startswith("offline-run-")
    keys = {k for h in _read_run(run_dir)["history"] for k in h}
    assert "train/loss" in keys


def test_a_resumed_run_dir_logs_into_the_same_run_and_the_config_holds_each_node_once(tmp_path):
    from polo.loggers import logged_config, run_id

    cfg = {"sim": {"seed": 7}, "agent": {"beta": 3},
           "runner": {"sim": {"seed": 7}, "episodes": 10, "agent": {"beta": 3}}}
    ids = []
    for step in (1, 2):  # the run, then its resumption (another process, the same run dir)
        lg = wandb(project="polo-test")
        lg.start(name="job", config=cfg, output_dir=str(tmp_path), group="oracle")
        ids.append(lg.run.id)
        lg.log({"episode/success": 1.0}, step=step)
        lg.finish(0)
    assert ids[0] == ids[1] == run_id(str(tmp_path))
    names = [d.name for d in (tmp_path / "wandb").glob("offline-run-*")]
    assert len(names) == 2 and all(ids[0] in n for n in names), (names, ids)  # one run id
    assert logged_config(cfg)["runner"] == {"episodes": 10}
    assert _read_run(next((tmp_path / "wandb").glob("offline-run-*")))["config"]["runner"] == {
        "episodes": 10}
    other = tmp_path / "other"
    other.mkdir()
    assert run_id(str(other)) != ids[0]
