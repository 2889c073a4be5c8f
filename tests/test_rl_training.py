"""The RL training's parts without a simulator: the run directory's files
(:mod:`polo.rl.checkpoints`), the STOP mask (:mod:`polo.rl.heads`), a rollout's row
(:mod:`polo.rl.callback`). ``runner=train_rl`` end to end: tests/test_rl.py, tests/test_bc.py."""

from __future__ import annotations

import json
import zipfile
from types import SimpleNamespace

import pytest
import torch

from polo.errors import CheckpointError
from polo.rl.checkpoints import RunFiles
from polo.rl.heads import STOP_MASK_LOGIT, mask_stop, save_model, stop_unmasked
from polo.types import Action


class FakeModel:
    """What the run directory and the heads use of an SB3 model."""

    def __init__(self, num_timesteps: int = 0):
        self.num_timesteps = num_timesteps
        self.policy = SimpleNamespace(action_net=torch.nn.Linear(3, len(Action)))
        self.saved_bias = None

    def save(self, path):
        self.saved_bias = self.policy.action_net.bias.detach().clone()
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("data", json.dumps({"num_timesteps": self.num_timesteps}))


def test_checkpoints_are_pruned_to_the_newest(tmp_path):
    files = RunFiles(tmp_path, keep_checkpoints=2)
    for n in (64, 128, 192):
        assert files.save_checkpoint(FakeModel(n)) == files.checkpoint_dir / f"ppo_{n}.zip"
    assert sorted(p.name for p in files.checkpoint_dir.iterdir()) == ["ppo_128.zip",
                                                                      "ppo_192.zip"]


def test_seed_from_copies_the_policy_and_its_log(tmp_path):
    src = tmp_path / "assets"
    src.mkdir()
    FakeModel(320).save(src / "policy.zip")
    (src / "train_log.jsonl").write_text('{"phase": "bc", "timesteps": 0}\n')
    files = RunFiles(tmp_path / "run", keep_checkpoints=3)
    files.output_dir.mkdir()
    assert files.seed_from(src / "policy.zip") == (320, files.checkpoint_dir / "ppo_320.zip")
    assert files.read_log() == [{"phase": "bc", "timesteps": 0}]
    (src / "bad.zip").write_text("not a zip")
    with pytest.raises(CheckpointError, match="runner.resume_from: .*bad.zip is not a policy"):
        files.seed_from(src / "bad.zip")


def test_log_rows_reach_the_file_and_train_metrics_the_logger(tmp_path):
    logged = []
    logger = SimpleNamespace(log=lambda values, step: logged.append((values, step)))
    files = RunFiles(tmp_path, keep_checkpoints=1)
    files.append_log({"phase": "ppo", "timesteps": 32, "train/success": 0.5,
                      "train/ep_len_mean": None}, logger)
    files.append_log({"phase": "bc", "timesteps": 0}, None)
    assert logged == [({"train/success": 0.5}, 32)]
    assert files.keep_log_rows(lambda r: r["phase"] == "ppo") == [files.read_log()[0]]
    assert [r["phase"] for r in files.read_log()] == ["ppo"]


def test_stop_mask_is_lifted_for_saving_and_restored(tmp_path):
    """Lifted and restored up to float32 rounding (the logit moves by 50 and back)."""
    model = FakeModel()
    stop = int(Action.STOP)
    b0 = model.policy.action_net.bias.detach().clone()
    mask_stop(model, True)
    mask_stop(model, True)  # already masked: no second push
    bias = model.policy.action_net.bias.detach()
    assert float(b0[stop] - bias[stop]) == pytest.approx(STOP_MASK_LOGIT)
    save_model(model, tmp_path / "policy.zip")
    assert torch.allclose(model.saved_bias, b0, atol=1e-5)  # saved unmasked
    assert model._polo_stop_masked  # masked again after saving
    with stop_unmasked(model):
        assert torch.allclose(model.policy.action_net.bias, b0, atol=1e-5)
    mask_stop(model, False)
    assert torch.allclose(model.policy.action_net.bias, b0, atol=1e-5)


def test_rollout_row_holds_episode_means_and_finite_losses():
    pytest.importorskip("stable_baselines3")
    from polo.rl.callback import rollout_metrics

    model = SimpleNamespace(
        num_timesteps=96, _polo_actor_frozen=True,
        ep_info_buffer=[{"r": 1.0, "l": 10, "success": 1.0}, {"r": 0.0, "l": 30}],
        logger=SimpleNamespace(name_to_value={"train/value_loss": 0.25,
                                              "train/approx_kl": float("nan")}))
    row = rollout_metrics(model, 12.345, env_steps_offset=1000, critic_warmup_steps=64)
    assert row == {"phase": "ppo", "timesteps": 96, "env_steps": 1096, "critic_warmup_steps": 64,
                   "actor_frozen": True, "wall_s": 12.35, "train/ep_rew_mean": 0.5,
                   "train/ep_len_mean": 20.0, "train/success": 1.0,
                   "train/episodes_window": 2, "train/value_loss": 0.25}
