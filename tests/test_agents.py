"""Every map-based agent finds the object in a small, easy house with perfect perception."""

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from hydra.utils import instantiate  # noqa: E402

from polo.episode import run_episode  # noqa: E402
from polo.testing import CONF_DIR as CONF  # noqa: E402
from polo.testing import compose_config, config_node  # noqa: E402

EASY = ["detector=gt", "sim.min_rooms=3", "sim.max_rooms=3", "sim.min_receptacles=6",
        "sim.clutter=false"]
AGENTS = ["fbe", "max_coverage", "max_prob", "polo_2d", "polo_r", "polo_exact", "polonet"]
# Every agent finds the object under the default protocol. Under protocol v1 (the paper-era
# tables'), deciding in fp32, POLoNet's goals in this house lie beyond a gap the planner counts as
# passable and the follower cannot take: the robot shuttles between two cells in front of it for
# the rest of the episode (a stall). With agent.block_stalled_passage the watchdog blocks the gap,
# not only the goal (docs/search.md); the case checks that the option acts.
EXTRA = {"polonet": ["protocol=v1", "agent.block_stalled_passage=true"]}


def build(agent, tmp_path, extra=()):
    cfg = compose_config([f"agent={agent}", *EASY, *extra], tmp_path)
    return (instantiate(cfg.sim), instantiate(cfg.detector), instantiate(cfg.mapper),
            instantiate(cfg.agent))


@pytest.fixture(scope="module")
def easy_episode(tmp_path_factory):
    sim, *_ = build("fbe", tmp_path_factory.mktemp("ep"))
    eps = sim.episodes("val", 8)
    return min(eps, key=lambda e: e.shortest_path)


@pytest.mark.parametrize("agent", AGENTS)
def test_agent_finds_object_in_easy_house(agent, easy_episode, tmp_path):
    if not (CONF / "agent" / f"{agent}.yaml").exists():
        pytest.skip(f"agent={agent} not configured")
    sim, det, mapper, ag = build(agent, tmp_path, EXTRA.get(agent, ()))
    res = run_episode(sim=sim, detector=det, mapper=mapper, agent=ag, episode=easy_episode,
                      max_steps=500, checked_distance=config_node("runner")["checked_distance"])
    assert res["success"] == 1.0, {k: res[k] for k in ("steps", "path_length", "called_stop")}
    assert 0 < res["spl"] <= 1
    if agent in EXTRA:  # the fix acted: a passage was blocked on the way
        assert ag._blocked_passages >= 1


class _TableScorer:
    """Sums from a fixed [Y, X] table; records the candidates of every call."""

    def __init__(self, table):
        self.table, self.calls = table, []

    def select_candidates(self, mask, rng):
        return np.argwhere(mask)

    def sums(self, grid, cand):
        self.calls.append(np.asarray(cand).copy())
        v = self.table[cand[:, 0], cand[:, 1]].astype(np.float64)
        return v, np.zeros_like(v)


def _lazy_setup(tmp_path, stale, fresh):
    from polo.types import GridSpec2D, ScoringGrid

    cfg = compose_config(["agent=polo_r", "agent.lambda_=0"], tmp_path)
    ag = instantiate(cfg.agent)
    g = GridSpec2D(origin_x=0.0, origin_y=0.0, resolution=0.1, ny=10, nx=10)
    grid = ScoringGrid(state=np.zeros((3, 10, 10), np.int8),
                       prob=np.zeros((3, 10, 10), np.float32), grid=g)
    iy, ix = np.mgrid[:10, :10]
    wx, wy = g.cell_to_world(iy.ravel(), ix.ravel())
    ag._scored = (0, wx, wy, stale.ravel().astype(float), np.zeros(100))
    ag.scorer = _TableScorer(fresh)
    return ag, grid, np.ones((10, 10), bool), np.zeros((10, 10))


def test_lazy_rescore_matches_full_argmax_when_stale_scores_bound_fresh(tmp_path):
    rng = np.random.default_rng(0)
    stale = rng.uniform(1, 2, (10, 10))
    fresh = stale * rng.uniform(0.5, 1.0, (10, 10))  # exploring only lowered every score
    ag, grid, ok, cost = _lazy_setup(tmp_path, stale, fresh)
    goal = ag._lazy_goal(grid, ok, cost)
    assert goal is not None
    gy, gx = grid.grid.world_to_cell(*goal)
    assert fresh[gy, gx] == fresh.max()  # the true argmax ...
    n_scored = sum(len(c) for c in ag.scorer.calls)
    assert n_scored < 100 and all(len(c) <= ag.lazy_rescore for c in ag.scorer.calls)  # ... lazily


def test_lazy_rescore_falls_back_to_a_full_scoring_when_the_test_fails(tmp_path):
    stale = np.linspace(2, 1, 100).reshape(10, 10)
    fresh = np.full((10, 10), 0.01)  # every candidate lost its value: the bound never closes
    ag, grid, ok, cost = _lazy_setup(tmp_path, stale, fresh)
    assert ag._lazy_goal(grid, ok, cost) is None
    assert sum(len(c) for c in ag.scorer.calls) <= max(ag.lazy_rescore, 25) + ag.lazy_rescore


def test_a_scorer_must_follow_the_contract(tmp_path):
    from hydra.utils import instantiate

    from polo.types import Scorer

    cfg = compose_config(["agent=polo_r"], tmp_path)
    agent = instantiate(cfg.agent)
    assert isinstance(agent.scorer, Scorer)

    class _NoSelect:
        def sums(self, grid, cand):
            return np.zeros(len(cand)), np.zeros(len(cand))

    with pytest.raises(Exception, match="agent.scorer: _NoSelect is not a scorer"):
        instantiate(cfg.agent, scorer=_NoSelect())  # Hydra wraps the ConfigError


# -- the episode loop's contract with agents and hooks --------------------------------------------
def test_the_loop_names_what_an_agent_lacks_and_base_agent_gives_the_defaults(easy_episode,
                                                                             tmp_path):
    from polo.errors import ConfigError
    from polo.types import Action, BaseAgent

    sim, det, mapper, _ = build("fbe", tmp_path)
    kw = dict(sim=sim, detector=det, mapper=mapper, episode=easy_episode, max_steps=3,
              checked_distance=config_node("runner")["checked_distance"])

    class Bare:  # reset and act only: no name, flags, seed or set_truth
        def reset(self, task, camera):
            pass

        def act(self, percept):
            return Action.STOP

    with pytest.raises(ConfigError, match=r"Bare lacks name, uses_maps, uses_beta, needs_truth, "
                                          r"last_info, seed, set_truth of the Agent protocol"):
        run_episode(agent=Bare(), **kw)

    class Stopper(Bare, BaseAgent):
        name = "stopper"

    res = run_episode(agent=Stopper(), **kw)
    assert res["called_stop"] and res["steps"] == 1 and res["stop_reason"] is not None
    with pytest.raises(TypeError, match="stopper does not take ground truth"):
        Stopper().set_truth(None)


def test_hooks_see_the_context_and_the_coverage_figures_in_order(easy_episode, tmp_path):
    sim, det, mapper, ag = build("fbe", tmp_path)
    seen = []

    class Probe:
        def start(self, ctx):
            self.ctx = ctx
            assert ctx.episode is easy_episode and ctx.agent is ag and ctx.mapper is mapper
            assert ctx.truth is sim.truth and ctx.house is sim.house and ctx.metrics == {}

        def step(self, step, percept, action, info):
            # the coverage hook ran first: its running areas are the record's curve so far
            seen.append((step, dict(self.ctx.metrics), percept.obs is self.ctx.obs))

        def end(self, result):
            # the coverage and stall hooks ended before this one
            assert "explored_curve" in result and "stalled" in result
            return {"probe_steps": len(seen)}

    res = run_episode(sim=sim, detector=det, mapper=mapper, agent=ag, episode=easy_episode,
                      max_steps=12, checked_distance=config_node("runner")["checked_distance"],
                      hooks=(Probe(),))
    assert res["probe_steps"] == res["steps"] == len(res["explored_curve"]) - (
        0 if res["called_stop"] else 1)  # a timed-out episode also counts its last view
    assert [s for s, _, _ in seen] == list(range(res["steps"]))
    assert all(same for _, _, same in seen)
    assert [m["explored_area"] for _, m, _ in seen] == pytest.approx(
        res["explored_curve"][: res["steps"]], abs=1e-3)  # the curve is rounded to 3 places
    assert seen[0][1]["path_length"] == 0.0 and seen[-1][1]["path_length"] <= res["path_length"]
