"""POLoNet at scale: label sampling near promising cells, the decision loss and regret, bf16
precision selection, and the evaluation summary (metrics.json)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from polo.errors import ConfigError
from polo.learning import precision
from polo.learning.system import PoloNetSystem, decision_terms
from polo.testing import make, system_kwargs
from polo.types import GridSpec2D, ScoringGrid

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _room(n: int = 40) -> ScoringGrid:
    """A free room (floor occupied at layer 0, free above) with one promising voxel column."""
    state = np.full((15, n, n), ScoringGrid.FREE, np.int8)
    state[0] = ScoringGrid.OCCUPIED
    prob = np.zeros((15, n, n), np.float32)
    state[8, 5, 5] = ScoringGrid.OCCUPIED
    prob[8, 5, 5] = 0.4  # a promising voxel (>= delta 0.05) in the corner
    return ScoringGrid(state=state, prob=prob, grid=GridSpec2D(0.0, 0.0, 0.1, n, n))


class _FakeScorer:
    delta = 0.05

    def select_candidates(self, mask, rng):
        return np.argwhere(mask)

    def sums(self, grid, cand):
        return np.ones(len(cand)), np.zeros(len(cand))


def _datagen(**kw):
    from polo.types import BaseAgent

    class _Agent(BaseAgent):
        def act(self, p):
            return 0

        def reset(self, *a):
            pass

    return make("runner", ["runner=datagen"], sim=None, detector=None, mapper=None,
                scorer=_FakeScorer(), agents={"a": _Agent(), "b": _Agent()},
                output_dir="unused", splits={"train": 1}, **{"agent_cycle": None, **kw})


# -- label sampling ------------------------------------------------------------------------------
def test_label_cells_are_uniform_draws_plus_cells_near_promising_voxels():
    from polo.learning.datagen import PairLabeller
    from polo.learning.features import navigable_cells, promising_neighbourhood

    def labeller(**kw):
        return PairLabeller(_FakeScorer(), **{"label_stride": 2, "min_labels": 16,
                                              "promising_radius": 2.0, **kw})

    grid = _room()
    near = promising_neighbourhood(grid, 0.05, 1.0)
    assert near[5, 5] and near[5, 14] and not near[5, 16] and not near[30, 30]
    dg = labeller(label_cells=20, promising_cells=15, promising_radius=1.0)
    cand = dg.label_candidates(grid, np.random.default_rng(0))
    nav = {tuple(c) for c in navigable_cells(grid)}
    assert all(tuple(c) in nav for c in cand)
    assert len({tuple(c) for c in cand}) == len(cand)  # no duplicates
    n_near = int(near[cand[:, 0], cand[:, 1]].sum())
    # 15 drawn near the voxel (a ~3% neighbourhood of the room) + what the uniform 20 hit there
    assert 15 <= n_near <= 35 and 20 <= len(cand) <= 35
    again = dg.label_candidates(grid, np.random.default_rng(0))
    assert np.array_equal(cand, again)  # the episode seed fixes the labels
    lattice = labeller(label_cells=None, label_stride=4, promising_cells=0).label_candidates(
        grid, np.random.default_rng(0))
    assert len(lattice) == pytest.approx(len(nav) / 16, rel=0.2)


def test_pair_collector_snapshots_every_n_steps_and_maps_for_a_map_free_agent():
    from types import SimpleNamespace as NS

    from polo.learning.datagen import PairCollector, PairLabeller
    from polo.types import Percept

    class _Mapper:
        def __init__(self):
            self.calls = []

        def reset(self, pose, camera, task):
            self.calls.append(("reset", task.goal_category))

        def update(self, obs, detection):
            self.calls.append("update")

        def scoring_grid(self, x, y, size):
            return _room(size)

    labeller = PairLabeller(_FakeScorer(), label_stride=2, label_cells=10, promising_cells=0,
                            promising_radius=2.0, min_labels=1)
    ep = NS(episode_id="e1", goal_category="cup", receptacle_category="table", house_seed=7)
    obs = NS(pose=NS(x=1.0, y=2.0, yaw=0.5))
    for loop_maps in (True, False):  # the episode loop keeps the map / the hook keeps it
        mapper = _Mapper()
        hook = PairCollector(labeller, mapper=mapper, camera=None, snapshot_every=3, size=32,
                             seed=0)
        hook.start(NS(episode=ep, agent=NS(name="fbe"), mapper=mapper if loop_maps else None))
        for t in range(7):
            hook.step(t, Percept(obs=obs, detection=None, maps=None), 0, None)
        assert [p["step"] for p in hook.pairs] == [0, 3, 6]
        assert mapper.calls == ([] if loop_maps else [("reset", "cup")] + ["update"] * 7)
        assert {p["agent"] for p in hook.pairs} == {"fbe"} and hook.end({}) == {}
        assert all(p["masks"].sum() == 10 and p["house_seed"] == 7 for p in hook.pairs)


def test_agent_cycle_weights_the_mix_and_names_must_exist():
    dg = _datagen(agent_cycle=["a", "b", "a"])
    assert len(dg.agents) == 3 and dg.agents[0] is dg.agents[2] is not dg.agents[1]
    with pytest.raises(ConfigError, match="agent_cycle"):
        _datagen(agent_cycle=["a", "nope"])
    with pytest.raises(ConfigError, match="label_cells"):
        _datagen(label_cells=0)


# -- decision loss and regret ----------------------------------------------------------------------
def _pairs(b: int = 3, s: int = 16, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    y = torch.rand(b, 2, s, s, generator=g)
    y[:, 1] *= (torch.rand(b, 1, 1, generator=g) > 0.3)  # some pairs without exploitation
    m = torch.rand(b, s, s, generator=g) < 0.5
    cost = torch.rand(b, s, s, generator=g) * 10
    cost[:, 0, 0] = float("inf")
    return y, m, cost


def test_decision_terms_zero_regret_for_the_exact_scores_and_a_real_value_otherwise():
    y, m, cost = _pairs()
    scale = torch.tensor([2.0, 1.0])
    loss, reg = decision_terms(y, y, m, cost, label_scale=scale, betas=[1.0, 5.0],
                               lambda_=0.1, tau=0.05)
    assert float(loss) == pytest.approx(0.0, abs=1e-6)
    assert all(torch.allclose(r, torch.zeros_like(r)) for r in reg.values())
    # swap the exploration map for its mirror: the argmax moves and the regret is positive,
    # equal to a direct numpy computation of (best - exact at the pick) / best
    pred = y.flip(-1)
    loss, reg = decision_terms(pred, y, m, cost, label_scale=scale, betas=[5.0],
                               lambda_=0.1, tau=0.05)
    assert float(loss) > 0
    for i in range(len(y)):
        sel = (m[i] & torch.isfinite(cost[i])).numpy()
        w = 5.0 * 1.0 / 2.0
        d = np.exp(-0.1 * cost[i].numpy()[sel])
        t = (y[i, 0].numpy()[sel] + w * y[i, 1].numpy()[sel]) * d
        p = (pred[i, 0].numpy()[sel] + w * pred[i, 1].numpy()[sel]) * d
        expect = (t.max() - t[np.argmax(p)]) / t.max()
        assert float(reg[5.0][i]) == pytest.approx(expect, rel=1e-5, abs=1e-6)


def test_decision_loss_trains_the_ranking():
    torch.manual_seed(0)
    y, m, cost = _pairs(b=2, s=16)
    pred = torch.zeros_like(y, requires_grad=True)
    opt = torch.optim.Adam([pred], lr=0.05)
    first = None
    for _ in range(60):
        loss, reg = decision_terms(pred, y, m, cost, label_scale=torch.ones(2), betas=[1.0, 5.0],
                                   lambda_=0.1, tau=0.05)
        first = float(loss.detach()) if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss.detach()) < 0.5 * first
    assert max(float(r.nanmean()) for r in reg.values()) < 0.05


def test_system_logs_regret_and_validates_its_loss_settings():
    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    sysm = PoloNetSystem(net=net, model_kwargs=net.config, label_scale=[1.0, 1.0],
                         **{**system_kwargs(), "exploit_weight": 5.0, "rank_weight": 0.1})
    logged = {}
    sysm.log = lambda k, v, **kw: logged.__setitem__(k, float(v))
    y, m, cost = _pairs(b=2, s=16)
    x = torch.rand(2, 15, 16, 16)
    loss = sysm._step((x, y, m, cost), "train")
    assert loss.requires_grad and {"train/loss", "train/l1", "train/rank"} <= set(logged)
    sysm._step((x, y, m, cost), "val")
    assert {"val/mae", "val/regret", "val/regret_b1", "val/regret_b5"} <= set(logged)
    assert 0 <= logged["val/regret"] <= 1
    for bad in ({"rank_weight": -1}, {"tau": 0}, {"betas": []}):
        with pytest.raises(ConfigError):
            PoloNetSystem(net=net, model_kwargs=net.config, label_scale=[1.0, 1.0],
                          **{**system_kwargs(), **bad})


# -- precision -------------------------------------------------------------------------------------
def test_precision_auto_follows_the_hardware_and_rejects_unknown_values(monkeypatch):
    monkeypatch.setattr(precision, "bf16_supported", lambda device="cpu": False)
    assert precision.resolve("auto") == "fp32"
    assert precision.lightning_precision("auto") == "32-true"
    monkeypatch.setattr(precision, "bf16_supported", lambda device="cpu": True)
    assert precision.resolve("auto") == "bf16"
    assert precision.lightning_precision("auto") == "bf16-mixed"
    assert precision.resolve("fp32") == "fp32" and precision.resolve("bf16") == "bf16"
    assert precision.lightning_precision("16-mixed") == "16-mixed"  # Lightning's own pass
    with pytest.raises(ConfigError, match="precision"):
        precision.resolve("fp8")


def test_scorer_bf16_matches_fp32_within_bf16_rounding(tmp_path):
    from polo.learning.checkpoint import save_checkpoint

    torch.manual_seed(0)
    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    path = save_checkpoint(tmp_path / "n.pt", net=net, model_kwargs=net.config,
                           label_scale=[1.0, 1.0])
    x = np.random.default_rng(0).uniform(-1, 1, (15, 32, 32)).astype(np.float32)

    def scorer(prec: str):  # scorer=polonet at this precision, torch's threads left alone
        return make("scorer", ["+scorer=polonet"], checkpoint=str(path), num_threads=None,
                    precision=prec)

    a, b = scorer("fp32").predict(x), scorer("bf16").predict(x)
    assert a.dtype == b.dtype == torch.float32 and not torch.equal(a, b)
    assert float((a - b).abs().max()) < 0.05 * float(a.abs().max()) + 1e-3
    with pytest.raises(ConfigError, match="scorer.precision"):
        scorer("half")


# -- evaluation summary ------------------------------------------------------------------------
def test_eval_writes_metrics_with_median_regret_and_the_polo_r_reference(tmp_path):
    from polo.learning.checkpoint import save_checkpoint
    from polo.learning.shards import write_shard

    rng = np.random.default_rng(0)
    s, pairs = 32, []
    for i in range(6):
        label = np.zeros((2, s, s), np.float32)
        mask = rng.random((s, s)) < 0.6
        label[0][mask] = rng.random(mask.sum()) * 10
        label[1][mask] = rng.random(mask.sum()) * (i % 2) * 10
        pairs.append({"inputs": rng.uniform(-1, 1, (15, s, s)).astype(np.float16),
                      "labels": label, "masks": mask,
                      "path_cost": (rng.random((s, s)) * 5).astype(np.float16),
                      "house_seed": i, "step": 0, "pose": (0, 0, 0), "episode_id": f"e{i}",
                      "agent": "x"})
    split = tmp_path / "data" / "test"
    split.mkdir(parents=True)
    write_shard(split / "shard-000-00000.npz", pairs)
    (split / "index.json").write_text(json.dumps(
        {"shards": [{"file": "shard-000-00000.npz", "pairs": 6, "episodes": [], "houses": []}]}))
    net = make("model", ["+model=unet"], base_channels=4, depth=2)
    ckpt = save_checkpoint(tmp_path / "n.pt", net=net, model_kwargs=net.config,
                           label_scale=[10.0, 10.0], info={"train_pairs": 123})
    out = tmp_path / "docs" / "metrics.json"
    res = make("runner", ["runner=eval_polonet"], data_dir=str(tmp_path / "data"),
               output_dir=str(tmp_path / "ev"), checkpoints={"polonet": str(ckpt)},
               sample_candidates=20, metrics_path=str(out), precision="fp32").run()
    m = json.loads(out.read_text())
    assert m["test_pairs"] == 6 and m["train_pairs"] == 123
    assert set(m["regret_median"]) == {"polonet", "polo_r_20", "random"}
    assert set(m["regret_median"]["polonet"]) == {"1", "3", "5"}
    # exact POLo on a 20-of-~600 share of the labelled cells: below random
    for b in ("1", "3", "5"):
        assert 0 <= m["regret_median"]["polo_r_20"][b] < m["regret_median"]["random"][b]
    assert m["mae_on_exploitation_cells"]["polonet"] is not None
    assert res["rows"][0]["regret"]["beta=5,lambda=0.1"]["median"] is not None


def test_navigable_cells_read_back_from_the_network_input_match_the_grid():
    from polo.learning.decisions import navigable_from_input
    from polo.learning.features import navigable_mask, polonet_input
    from polo.testing.grids import synthetic_house_grid

    grid, _ = synthetic_house_grid(seed=3, size=64, room=30)
    stored = polonet_input(grid).astype(np.float16)  # as datagen stores it
    expect = navigable_mask(grid)
    assert expect.any() and np.array_equal(navigable_from_input(stored), expect)
