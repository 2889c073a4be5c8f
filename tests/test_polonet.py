"""POLoNet: datagen -> train -> eval end to end, augmentation vs exact POLo, overfitting,
checkpoints."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch

from polo.errors import CheckpointError, ConfigError
from polo.learning.augment import augment_pair, dihedral, translate
from polo.learning.checkpoint import load_checkpoint, save_checkpoint
from polo.learning.features import navigable_cells, path_cost_from_center, polonet_input
from polo.learning.system import PoloNetSystem, masked_l1
from polo.testing import make, system_kwargs
from polo.types import GridSpec2D, ScoringGrid

ROOT = Path(__file__).resolve().parents[1]


def polonet_scorer(checkpoint: str):
    """``scorer=polonet`` on ``checkpoint``, leaving torch's thread count alone (the YAML's 1
    is for eval jobs)."""
    return make("scorer", ["+scorer=polonet"], checkpoint=checkpoint, num_threads=None)


def _have(*mods: str) -> bool:
    try:
        return all(importlib.util.find_spec(m) is not None for m in mods)
    except ModuleNotFoundError:
        return False


HAVE_SCORER = _have("polo.scoring.polo", "polo.testing.grids")
HAVE_STACK = HAVE_SCORER and _have("polo.sim.mujoco_sim", "polo.mapping.voxel_map",
                                   "polo.perception.detector", "polo.agents.map_agent")


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _grid(size: int = 64, seed: int = 0) -> ScoringGrid:
    from polo.testing.grids import synthetic_house_grid

    g, _ = synthetic_house_grid(seed=seed, size=size, room=30)
    return g


def _rotated(grid: ScoringGrid, k: int) -> ScoringGrid:
    return ScoringGrid(state=np.ascontiguousarray(dihedral(grid.state, k)),
                       prob=np.ascontiguousarray(dihedral(grid.prob, k)), grid=grid.grid)


# -- features and augmentation ------------------------------------------------------------------
def test_input_and_candidates_follow_the_contract():
    state = np.full((15, 8, 8), ScoringGrid.UNKNOWN, np.int8)
    prob = np.full((15, 8, 8), 0.05, np.float32)
    state[:, 2:6, 2:6] = ScoringGrid.FREE
    prob[:, 2:6, 2:6] = 0.0
    state[7, 3, 3], prob[7, 3, 3] = ScoringGrid.OCCUPIED, 0.7  # a table top at 0.7 m
    g = ScoringGrid(state=state, prob=prob, grid=GridSpec2D(0, 0, 0.1, 8, 8))
    x = polonet_input(g)
    assert x.dtype == np.float32 and x.shape == (15, 8, 8)
    assert (x[state == ScoringGrid.UNKNOWN] == -1).all() and x[7, 3, 3] == pytest.approx(0.7)
    assert (x[state == ScoringGrid.FREE] == 0).all()
    cells = {tuple(c) for c in navigable_cells(g)}
    assert len(cells) == 15 and (3, 3) not in cells  # under the table is not navigable
    assert len(navigable_cells(g, stride=2)) == 4  # (2,2), (2,4), (4,2), (4,4)
    pc = path_cost_from_center(g)
    assert pc[4, 4] == 0 and pc[4, 5] == pytest.approx(0.1) and np.isinf(pc[3, 3])
    assert np.isfinite(pc[2:6, 2:6]).sum() == 15


def test_dihedral_group_and_translation():
    a = np.arange(2 * 6 * 6, dtype=np.float32).reshape(2, 6, 6)
    for k in range(8):
        b = dihedral(a, k)
        assert b.shape == a.shape and sorted(b.ravel()) == sorted(a.ravel())
    assert np.array_equal(dihedral(dihedral(a, 1), 3), a)
    t = translate(a, 2, -1, 0.0)
    assert np.array_equal(t[:, 2:, :5], a[:, :4, 1:]) and (t[:, :2] == 0).all()
    rng = np.random.default_rng(0)
    out = augment_pair({"input": a, "label": a[:1], "mask": a[0] > 30}, rng, max_shift=2)
    # the same transform hit every array
    assert np.array_equal(out["mask"], out["label"][0] > 30)


@pytest.mark.skipif(not HAVE_SCORER, reason="polo.scoring.polo (exact POLo) not available yet")
@pytest.mark.parametrize("elevation", [None, [-57.1, -2.9]])
def test_rotation_augmentation_commutes_with_exact_polo(elevation):
    """Rotating the map by 90 degrees rotates the exact labels (the ray set is symmetric under
    quarter turns: exact), for every elevation and for the camera's (protocol v1 / v6 labels);
    mirroring mirrors them up to the ray discretisation: < 0.5% per cell with every elevation;
    with the camera's fewer, shallower rays the sparse exploitation sums move more (one cell of
    33 by 43% here, 2.3% over all), the exploration sums stay within 0.5%."""
    g = _grid(48)
    cand = navigable_cells(g, stride=3)
    assert len(cand) > 10
    mask = np.zeros((48, 48), bool)
    mask[cand[:, 0], cand[:, 1]] = True
    for n_azimuth, ks, rtol in ((64, (1, 2, 3), 1e-9), (640, (4, 5), 5e-3)):
        scorer = make("scorer", ["+scorer=polo"], n_azimuth=n_azimuth, n_elevation=8,
                      range_m=3.0, elevation_deg=elevation)
        e, x = scorer.sums(g, cand)
        lab = np.zeros((2, 48, 48))
        lab[0, cand[:, 0], cand[:, 1]], lab[1, cand[:, 0], cand[:, 1]] = e, x
        for k in ks:
            # the augmentation's own transform, applied to (map, labels, mask) together
            aug = {"input": g.state.astype(np.float32), "label": lab, "mask": mask}
            aug = {r: dihedral(a, k) for r, a in aug.items()}
            gk = _rotated(g, k)
            assert np.array_equal(gk.state, aug["input"])
            ek, xk = scorer.sums(gk, np.argwhere(aug["mask"]))
            np.testing.assert_allclose(ek, aug["label"][0][aug["mask"]], rtol=rtol, atol=1e-9)
            want = aug["label"][1][aug["mask"]]
            if elevation is None or k < 4:
                np.testing.assert_allclose(xk, want, rtol=rtol, atol=1e-6)
            else:
                off = np.abs(xk - want) > rtol * np.abs(want) + 1e-6
                assert off.sum() <= 1 and np.abs(xk - want).sum() <= 0.03 * want.sum()


# -- network, training system, checkpoint -------------------------------------------------------
def test_unet_shapes_and_ablation():
    for skip in (True, False):
        net = make("model", ["+model=unet"], base_channels=4, depth=3, skip_connections=skip)
        assert net(torch.zeros(2, 15, 32, 32)).shape == (2, 2, 32, 32)
    with pytest.raises(ValueError):
        net(torch.zeros(1, 15, 30, 30))
    with pytest.raises(ConfigError, match="model.depth"):
        make("model", ["+model=unet"], depth=0)


def test_overfits_a_tiny_batch():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    x = torch.from_numpy(np.where(rng.random((2, 15, 16, 16)) < 0.5, -1.0,
                                  rng.random((2, 15, 16, 16)) * 0.2).astype(np.float32))
    # a smooth target that depends on the input (blurred count of unknown voxels)
    y = torch.nn.functional.avg_pool2d((x < 0).float().mean(1, keepdim=True), 3, 1, 1)
    y = torch.cat([y, 0.5 * y.flip(-1)], 1)
    m = torch.ones(2, 16, 16, dtype=torch.bool)
    net = make("model", ["+model=unet"], base_channels=8, depth=2)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    first = None
    for _ in range(120):
        loss, _ = masked_l1(net(x), y, m)
        first = first if first is not None else float(loss.detach())
        opt.zero_grad()
        loss.backward()
        opt.step()
    net.eval()  # BatchNorm running stats must also have caught up
    final, _ = masked_l1(net(x), y, m)
    assert loss.item() < 0.1 * first and final.item() < 0.25 * first


def test_checkpoint_round_trip(tmp_path):
    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    p = save_checkpoint(tmp_path / "p.pt", net=net, model_kwargs=net.config,
                        label_scale=[100.0, 2.0], metrics={"val/mae": 0.1})
    net2, meta = load_checkpoint(p)
    x = torch.randn(1, 15, 16, 16)
    net.eval()
    assert torch.allclose(net(x), net2(x))
    assert meta["label_scale"] == [100.0, 2.0] and meta["metrics"]["val/mae"] == 0.1

    sc = polonet_scorer(str(p))
    g = ScoringGrid(state=np.zeros((15, 20, 20), np.int8), prob=np.full((15, 20, 20), 0.05,
                    np.float32), grid=GridSpec2D(0, 0, 0.1, 20, 20))  # padded to 20 -> 20
    cand = np.array([[3, 4], [10, 10]])
    e, xx = sc.sums(g, cand)
    dense = sc.dense(g)
    assert dense.shape == (2, 20, 20) and (dense >= 0).all()
    assert np.allclose(e, dense[0, [3, 10], [4, 10]])
    s = sc.score(g, cand, np.array([0.0, 1.0]), beta=3.0, lambda_=0.5)
    assert np.allclose(s, (e + 3 * xx) * np.exp(-0.5 * np.array([0.0, 1.0])), rtol=1e-5)


def test_checkpoint_knows_the_ray_set_of_its_labels(tmp_path):
    from polo.learning.checkpoint import DEFAULT_CHECKPOINT, label_elevation, resolve_checkpoint

    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    cam = [-57.1, -2.9]
    new = save_checkpoint(tmp_path / "cam.pt", net=net, model_kwargs=net.config,
                          label_scale=[1.0, 1.0],
                          info={"labels": {"scorer": {"elevation_deg": cam}}})
    old = save_checkpoint(tmp_path / "old.pt", net=net, model_kwargs=net.config,
                          label_scale=[1.0, 1.0])
    assert label_elevation(load_checkpoint(new)[1]) == cam
    assert label_elevation(load_checkpoint(old)[1]) is None  # made before the record: every ray
    assert polonet_scorer(str(new)).elevation_deg == cam
    assert make("scorer", ["+scorer=polonet"], checkpoint=str(new), num_threads=None,
                elevation_deg=cam).elevation_deg == cam
    for ckpt, asked in ((new, [-40.0, -2.9]), (old, cam)):
        with pytest.raises(ConfigError, match="elevation_deg") as e:
            make("scorer", ["+scorer=polonet"], checkpoint=str(ckpt), num_threads=None,
                 elevation_deg=asked)
        assert "\n" not in str(e.value) and ckpt.name in str(e.value)
    # a bare name is a shipped file; a path (or a bare name not shipped) is taken as given
    assert resolve_checkpoint("polonet.pt") == DEFAULT_CHECKPOINT
    assert resolve_checkpoint(None) == DEFAULT_CHECKPOINT
    assert resolve_checkpoint(str(new)) == str(new)
    assert resolve_checkpoint("not_shipped.pt") == "not_shipped.pt"
    # runner=eval_polonet names its rows' files as the scorer does: the first row's null is the
    # shipped network, the others' null a skipped row
    ev = make("runner", ["runner=eval_polonet"], data_dir=str(tmp_path), output_dir=str(tmp_path),
              checkpoints={"polonet": None, "wo_skip": None, "mine": "polonet.pt"})
    assert ev.checkpoints == {"polonet": DEFAULT_CHECKPOINT, "wo_skip": None,
                              "mine": DEFAULT_CHECKPOINT}


def test_label_config_of_a_split_must_be_one(tmp_path):
    import json

    from polo.errors import DataFileError
    from polo.learning.shards import read_label_config

    cfg = {"runner": {"scorer": {"elevation_deg": [-57.1, -2.9]}}, "protocol": {"x": 1}}
    (tmp_path / "index-000-of-002.json").write_text(json.dumps({"shards": [], "config": cfg}))
    assert read_label_config(tmp_path) == {"scorer": cfg["runner"]["scorer"], "protocol": {"x": 1}}
    cfg2 = {"runner": {"scorer": {"elevation_deg": None}}, "protocol": {"x": 1}}
    (tmp_path / "index-001-of-002.json").write_text(json.dumps({"shards": [], "config": cfg2}))
    with pytest.raises(DataFileError, match="different scorers"):
        read_label_config(tmp_path)


def test_missing_or_corrupt_checkpoint_is_one_line(tmp_path):
    with pytest.raises(CheckpointError, match="not found.*runner=datagen") as e:
        polonet_scorer(str(tmp_path / "nope.pt"))
    assert "\n" not in str(e.value) and "nope.pt" in str(e.value)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt") as e:
        polonet_scorer(str(bad))
    assert "\n" not in str(e.value) and "bad.pt" in str(e.value)
    torch.save({"format": "polonet-v1", "model": {"depth": 2}, "state_dict": {},
                "label_scale": [1.0, 1.0]}, tmp_path / "wrong.pt")
    with pytest.raises(CheckpointError, match="does not match"):
        polonet_scorer(str(tmp_path / "wrong.pt"))
    # a network of another shape: refused at load (outputs) or at its first decision (inputs)
    three = make("model", ["+model=unet"], base_channels=4, depth=2, out_channels=3)
    p = save_checkpoint(tmp_path / "three.pt", net=three, model_kwargs=three.config,
                        label_scale=[1.0, 1.0, 1.0])
    with pytest.raises(CheckpointError, match="predicts 3 channels; a scorer needs 2"):
        polonet_scorer(str(p))
    tall = make("model", ["+model=unet"], base_channels=4, depth=2, in_channels=16)
    p = save_checkpoint(tmp_path / "tall.pt", net=tall, model_kwargs=tall.config,
                        label_scale=[1.0, 1.0])
    g = ScoringGrid(state=np.zeros((15, 8, 8), np.int8), prob=np.zeros((15, 8, 8), np.float32),
                    grid=GridSpec2D(0, 0, 0.1, 8, 8))
    with pytest.raises(CheckpointError, match="takes 16 height layers, the map has 15") as e:
        polonet_scorer(str(p)).sums(g, np.array([[1, 1]]))
    assert "\n" not in str(e.value)


def test_system_logs_the_documented_keys():
    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    sysm = PoloNetSystem(net=net, model_kwargs=net.config, label_scale=[1.0, 1.0],
                         **system_kwargs())
    assert "net" not in sysm.hparams and sysm.hparams.label_scale == [1.0, 1.0]
    assert torch.equal(sysm.label_scale, torch.tensor([1.0, 1.0]))


# -- end to end: datagen in the simulator, fast_dev_run training, evaluation --------------------
def _compose(overrides, out: Path):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from polo.config import register_resolvers

    register_resolvers()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(out)
    HydraConfig.instance().set_config(cfg)
    return cfg


@pytest.mark.skipif(not HAVE_STACK, reason="simulator / mapper / exact scorer not available yet")
def test_datagen_train_eval_end_to_end(tmp_path):
    from hydra.utils import instantiate

    from polo.learning.data import open_split
    from polo.learning.shards import read_index

    data = tmp_path / "data"
    common = ["runner.max_steps=12", "runner.snapshot_every=6", "runner.label_stride=6",
              "runner.label_cells=null", "runner.progress=false", "runner.min_labels=1"]
    cfg = _compose(["runner=datagen", f"runner.output_dir={data}", "protocol=v2",
                    "runner.splits={train: 2, val: 0, test: 1}", *common], tmp_path / "dg")
    runner = instantiate(cfg.runner, _convert_="partial")
    # two cheap agents are enough here (the map agents need a real planner budget)
    runner.agents = [runner.agents[0], runner.agents[-1]]
    summary = runner.run()
    assert summary["train"]["pairs"] >= 2 and summary["test"]["pairs"] >= 1
    idx = read_index(data / "train")
    assert idx and idx[0]["houses"]
    arr = open_split(data / "train")
    assert arr["inputs"].shape[1:] == (15, 192, 192) and arr["inputs"].dtype == np.float16
    assert arr["masks"].any() and (arr["labels"][:, 0][arr["masks"]] > 0).all()
    # resuming does nothing new
    again = instantiate(cfg.runner, _convert_="partial")
    again.agents = runner.agents
    assert again.run()["train"]["new_pairs"] == 0

    dm = make("data", ["+data=polonet"], data_dir=str(data), batch_size=2)
    dm.setup("fit")
    assert len(dm.splits["val"]) >= 1 and min(dm.label_scale) > 0

    cfg = _compose(["runner=train", f"data.data_dir={data}", "model.base_channels=4",
                    "data.batch_size=2", "runner.fast_dev_run=true", "runner.progress=false",
                    "runner.num_threads=1",
                    f"runner.export_path={tmp_path / 'exp.pt'}"], tmp_path / "train")
    out = instantiate(cfg.runner, _convert_="partial").run()
    net, meta = load_checkpoint(out["checkpoint"])
    assert meta["model"]["base_channels"] == 4 and (tmp_path / "exp.pt").exists()
    # the checkpoint names what made its labels: the datagen run's exact scorer and protocol
    from polo.learning.checkpoint import label_elevation

    labels = meta["info"]["labels"]
    assert labels["scorer"]["class"] == "polo.scoring.polo.PoloScorer"
    assert label_elevation(meta) == [-57.1, -2.9] == list(runner.scorer.elevation_deg)
    # a second run starts from those weights (the decision loss on, bf16 where native)
    cfg = _compose(["runner=train", f"data.data_dir={data}", "model.base_channels=4",
                    "data.batch_size=2", "runner.fast_dev_run=true", "runner.progress=false",
                    "runner.num_threads=1", f"runner.init_checkpoint={out['checkpoint']}",
                    "runner.rank_weight=1.0"], tmp_path / "train2")
    assert instantiate(cfg.runner, _convert_="partial").run()["checkpoint"]
    # validation every n steps across epochs: one export per validation, named by step
    cfg = _compose(["runner=train", f"data.data_dir={data}", "model.base_channels=4",
                    "data.batch_size=2", "runner.progress=false", "runner.num_threads=1",
                    "runner.max_steps=4", "runner.val_check_interval=2"], tmp_path / "train4")
    res = instantiate(cfg.runner, _convert_="partial").run()
    steps = sorted(p.name for p in (tmp_path / "train4" / "epochs").glob("*.pt"))
    assert steps == ["step-000002.pt", "step-000004.pt"], steps
    assert load_checkpoint(res["checkpoint"])[1]["info"]["global_step"] == 4
    cfg = _compose(["runner=train", f"data.data_dir={data}", "runner.val_check_interval=0"],
                   tmp_path / "train5")
    with pytest.raises(Exception, match="runner.val_check_interval"):  # Hydra wraps ConfigError
        instantiate(cfg.runner, _convert_="partial")
    cfg = _compose(["runner=train", f"data.data_dir={data}", "runner.fast_dev_run=true",
                    f"runner.init_checkpoint={out['checkpoint']}"], tmp_path / "train3")
    with pytest.raises(ConfigError, match="init_checkpoint"):  # base 12 vs the file's 4
        instantiate(cfg.runner, _convert_="partial").run()

    cfg = _compose(["runner=eval_polonet", f"runner.data_dir={data}",
                    f"runner.checkpoints.polonet={out['checkpoint']}"], tmp_path / "ev")
    res = instantiate(cfg.runner, _convert_="partial").run()
    assert res["rows"][0]["status"] == "ok" and (tmp_path / "ev" / "polonet_eval.md").exists()


def test_beta_sensitivity_of_exact_labels():
    from polo.learning.decisions import beta_sensitivity

    cost = np.zeros((2, 1, 3))
    masks = np.ones((2, 1, 3), bool)
    labels = np.zeros((2, 2, 1, 3))
    # pair 0: cell 0 wins on exploration, cell 2 once exploitation weighs 3x -> the goal changes
    labels[0, 0, 0] = [10.0, 0.0, 7.0]
    labels[0, 1, 0] = [0.0, 0.0, 2.0]
    # pair 1: exploitation negligible -> the same goal at every beta
    labels[1, 0, 0] = [10.0, 5.0, 1.0]
    labels[1, 1, 0] = [0.0, 0.01, 0.0]
    out = beta_sensitivity(labels, masks, cost, [1.0, 3.0], [0.0])
    assert out["beta=3,lambda=0"]["changed"] == 0.5 and out["beta=3,lambda=0"]["pairs"] == 2
    # keeping the beta=1 goal (cell 0: 10) under beta=3 (best 7 + 6 = 13) -> regret 3/13, halved
    assert out["beta=3,lambda=0"]["regret"] == pytest.approx(0.5 * 3 / 13)
    # pair 2: no exploitation at all -> excluded from the conditional figures
    labels3 = np.concatenate([labels, np.zeros((1, 2, 1, 3))])
    labels3[2, 0, 0] = [1.0, 2.0, 3.0]
    ones, zeros = np.ones((3, 1, 3), bool), np.zeros((3, 1, 3))
    out3 = beta_sensitivity(labels3, ones, zeros, [1.0, 3.0], [0.0])
    v = out3["beta=3,lambda=0"]
    assert v["pairs"] == 3 and v["pairs_with_exploitation"] == 2
    assert v["changed"] == pytest.approx(1 / 3) and v["changed_given_exploitation"] == 0.5
    # beta=3 goals: pair 0 cell 2 (6 of 13), pair 1 cell 0 (no exploitation there: 0)
    assert v["exploit_share_given_exploitation"] == pytest.approx(0.5 * 6 / 13)
