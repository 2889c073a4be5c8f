"""Detector models: the gt detector is exact; detic_like misses far/small objects, confuses
similar classes, is reproducible per seed and validates its parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from polo.errors import ConfigError
from polo.perception import DeticLikeDetector, GroundTruthDetector
from polo.testing import camera, make
from polo.testing.scenes import BoxScene
from polo.types import Detector, Observation, Pose


def detic_like(**kw) -> DeticLikeDetector:
    """The detector of ``detector=detic_like`` with ``kw`` replaced."""
    return make("detector", ["detector=detic_like"], **kw)


CAM = camera()
CATS = {0: "floor", 1: "table", 2: "cup", 3: "vase"}


def _scene(cat_size=(0.09, 0.09, 0.10)) -> BoxScene:
    s = BoxScene()
    s.add((-0.5, -0.4, 0.0), (0.5, 0.4, 0.75), 1)
    sx, sy, sz = cat_size
    s.add((-sx / 2, -sy / 2, 0.75), (sx / 2, sy / 2, 0.75 + sz), 2)
    return s


def _view(scene: BoxScene, d: float, a: float) -> Observation:
    return scene.render(Pose(d * math.cos(a), d * math.sin(a), a + math.pi), CAM)


def test_protocol():
    assert isinstance(GroundTruthDetector(), Detector)
    assert isinstance(detic_like(), Detector)


def test_gt_detector_is_exact():
    rng = np.random.default_rng(0)
    ids = rng.integers(-1, 6, size=(160, 120)).astype(np.int32)
    ids[0, 0] = 99  # an id the house does not know
    cats = {0: "floor", 1: "cup", 2: "table", 3: "cup", 4: "bowl", 5: "table"}
    det = GroundTruthDetector()
    det.reset(
        goal_category="cup",
        receptacle_category="table",
        instance_categories=cats,
        camera=CAM,
        seed=0,
    )
    out = det(Observation(np.ones(ids.shape, np.float32), ids, Pose(0, 0, 0)))
    assert out.s_goal.dtype == np.float32 and out.s_goal.shape == ids.shape
    assert np.array_equal(out.s_goal == 1, np.isin(ids, [1, 3]))
    assert np.array_equal(out.s_recp == 1, np.isin(ids, [2, 5]))
    assert set(np.unique(out.s_goal)) <= {0.0, 1.0}


def _rate(det, d: float, trials: int, cats=CATS, goal="cup", scene=None) -> tuple[float, float]:
    scene = scene or _scene()
    hits, score = 0, []
    for t in range(trials):
        obs = _view(scene, d, 2 * math.pi * t / trials)
        det.reset(
            goal_category=goal,
            receptacle_category="table",
            instance_categories=cats,
            camera=CAM,
            seed=t,
        )
        out = det(obs)
        on = obs.instance_ids == 2
        s = out.s_goal[on]
        if (s > 0).any():
            hits += 1
            score.append(float(s.max()))
    return hits / trials, float(np.mean(score)) if score else 0.0


# mechanism tests pin the lenient area50=250 (the shipped default, 2000, is calibrated to the
# paper's gt-vs-DETIC gap and detects a cup at 1.5 m only ~1/4 of the time; see
# benchmarks/detector.py); the mechanisms tested here do not depend on it
MECH = {"area50": 250.0}


def test_detic_like_rate_falls_with_distance():
    det = detic_like(false_positive_rate=0.0, recp_false_positive_rate=0.0, **MECH)
    near, s_near = _rate(det, 1.5, 80)
    mid, _ = _rate(det, 3.0, 80)
    far, s_far = _rate(det, 5.0, 80)
    assert near > 0.65, near  # a cup is found most of the time within 1.5 m
    assert far < 0.12, far  # and rarely at 5 m
    assert near > mid > far
    assert s_near > s_far or far == 0.0  # scores are lower far away


def test_detection_uses_real_camera_resolution():
    """The same view at a different simulated resolution gives the same detection probability."""
    det = detic_like(**MECH)
    lo = camera(width=60, height=80)
    hi = camera(width=120, height=160)
    scene = _scene()
    probs = []
    for cam in (lo, hi):
        obs = scene.render(Pose(2.0, 0.0, math.pi), cam)
        n = (obs.instance_ids == 2).sum()
        probs.append(float(det.detection_probability(n * cam.ref_scale**2, 2.1)))
    assert probs[0] == pytest.approx(probs[1], rel=0.15)


def test_reproducible_per_seed_and_step():
    det = detic_like(false_positive_rate=2.0)
    obs = _view(_scene(), 2.0, 0.3)
    outs = []
    for seed in (5, 5, 6):
        det.reset(
            goal_category="cup",
            receptacle_category="table",
            instance_categories=CATS,
            camera=CAM,
            seed=seed,
        )
        outs.append([det(obs).s_goal for _ in range(4)])
    assert all(np.array_equal(a, b) for a, b in zip(outs[0], outs[1], strict=False))
    assert any(not np.array_equal(a, b) for a, b in zip(outs[0], outs[2], strict=False))


def test_confusion_fires_on_similar_class():
    _scene()
    cats = {0: "floor", 1: "table", 2: "vase"}
    always = detic_like(
        confusion={"vase": {"cup": 1.0}}, false_positive_rate=0.0, boundary_noise=0.0, **MECH
    )
    rate, _ = _rate(always, 1.2, 20, cats=cats)
    assert rate > 0.7
    never = detic_like(confusion={}, false_positive_rate=0.0)
    rate, _ = _rate(never, 1.2, 20, cats=cats)
    assert rate == 0.0


def test_false_positives_and_scores_in_range():
    det = detic_like(false_positive_rate=3.0, recp_false_positive_rate=0.0)
    scene = BoxScene().add((-0.5, -0.4, 0.0), (0.5, 0.4, 0.75), 1)  # no goal anywhere
    fired = 0
    for t in range(10):
        obs = _view(scene, 2.0, t)
        det.reset(
            goal_category="cup",
            receptacle_category="table",
            instance_categories=CATS,
            camera=CAM,
            seed=t,
        )
        out = det(obs)
        assert out.s_goal.min() >= 0 and out.s_goal.max() <= 1
        assert out.s_recp.min() >= 0 and out.s_recp.max() <= 1
        fired += int((out.s_goal > 0).any())
    assert fired >= 7
    quiet = detic_like(false_positive_rate=0.0)
    quiet.reset(
        goal_category="cup",
        receptacle_category="table",
        instance_categories=CATS,
        camera=CAM,
        seed=0,
    )
    assert not (quiet(_view(scene, 2.0, 0.0)).s_goal > 0).any()


def test_boundary_noise_changes_mask_edges_only():
    det = detic_like(
        boundary_noise=0.5, false_positive_rate=0.0, max_detect_prob=1.0, confusion={}
    )
    obs = _view(_scene((0.3, 0.3, 0.3)), 1.2, 0.0)
    det.reset(
        goal_category="cup",
        receptacle_category="table",
        instance_categories=CATS,
        camera=CAM,
        seed=1,
    )
    out = det(obs)
    truth = obs.instance_ids == 2
    got = out.s_goal > 0
    iou = (got & truth).sum() / (got | truth).sum()
    assert 0.6 < iou < 1.0


def test_config_errors_name_key():
    with pytest.raises(ConfigError, match="detector.area50"):
        detic_like(area50=0)
    with pytest.raises(ConfigError, match="detector.boundary_noise"):
        detic_like(boundary_noise=2)
    with pytest.raises(ConfigError, match="detector.confusion.cup"):
        detic_like(confusion={"cup": {"bowl": 0.7, "vase": 0.6}})


def test_configs_instantiate():
    from pathlib import Path

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    root = Path(__file__).resolve().parents[1] / "conf"
    assert isinstance(instantiate(OmegaConf.load(root / "detector/gt.yaml")), GroundTruthDetector)
    d = instantiate(OmegaConf.load(root / "detector/detic_like.yaml"))
    assert isinstance(d, DeticLikeDetector) and d.confusion["cup"]["bowl"] == 0.08
    # the mapper references the simulator's robot height: compose it inside the whole config
    from polo.testing import compose_config

    m = instantiate(compose_config(["mapper=voxel3d"]).mapper)
    from polo.mapping import DistanceWeightedLikelihood, Voxel3DMapper

    assert isinstance(m, Voxel3DMapper) and isinstance(m.likelihood, DistanceWeightedLikelihood)
