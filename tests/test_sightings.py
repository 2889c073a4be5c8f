"""Goal sightings (polo.metrics.sightings): when the goal was in view, from how close, whether the
detector fired, and which kind of failure an episode was."""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from hydra.utils import instantiate  # noqa: E402

from polo.episode import run_episode  # noqa: E402
from polo.metrics.sightings import GoalSightingHook, failure_kind  # noqa: E402
from polo.testing import compose_config  # noqa: E402
from polo.types import Detection  # noqa: E402

EASY = ["detector=gt", "sim.min_rooms=3", "sim.max_rooms=3", "sim.min_receptacles=6",
        "sim.clutter=false"]  # the easy house of tests/test_agents.py


class _Blind:
    """The ground-truth detector with every goal score set to 0: it never fires."""

    def __init__(self, det):
        self.det = det

    def reset(self, **kw):
        self.det.reset(**kw)

    def __call__(self, obs):
        d = self.det(obs)
        return Detection(np.zeros_like(d.s_goal), d.s_recp)


def _run(detector_wrap=None, steps=400):
    cfg = compose_config(["agent=fbe", *EASY])
    sim = instantiate(cfg.sim)
    ep = min(sim.episodes("val", 8), key=lambda e: e.shortest_path)
    det = instantiate(cfg.detector)
    return run_episode(sim=sim, detector=detector_wrap(det) if detector_wrap else det,
                       mapper=instantiate(cfg.mapper), agent=instantiate(cfg.agent), episode=ep,
                       max_steps=steps, checked_distance=cfg.runner.checked_distance,
                       hooks=(GoalSightingHook(),))


def test_a_found_goal_was_seen_close_and_detected():
    r = _run()
    assert r["success"] == 1.0
    assert r["goal_view_frames"] > 0 and r["goal_first_seen"] <= r["steps"]
    assert 0 < r["goal_close_detected"] <= r["goal_close_views"] <= r["goal_view_frames"]
    assert r["goal_detected_frames"] == r["goal_view_frames"]  # gt fires on every view
    assert r["goal_closest_view"] <= 1.5 and r["failure_kind"] is None


def test_a_detector_that_never_fires_is_a_perception_failure():
    r = _run(_Blind, steps=250)
    assert r["success"] == 0.0 and r["goal_detected_frames"] == 0
    assert r["goal_view_frames"] > 0
    assert r["failure_kind"] == ("missed" if r["goal_close_views"] else "never_close")


def test_failure_kinds():
    base = {"success": 0.0, "goal_view_frames": 5, "goal_close_views": 2,
            "goal_detected_frames": 0}
    assert failure_kind({**base, "success": 1.0}) is None
    assert failure_kind({"success": 0.0}) is None  # a record without sightings
    assert failure_kind({**base, "goal_view_frames": 0}) == "never_seen"
    assert failure_kind({**base, "goal_close_views": 0}) == "never_close"
    assert failure_kind(base) == "missed"
    assert failure_kind({**base, "goal_detected_frames": 1}) == "detected"
