"""CoverageTracker: explored floor area and closely checked promising area."""

from __future__ import annotations

import math

import numpy as np
import pytest

from polo.metrics.coverage import CoverageTracker
from polo.testing import camera, config_node
from polo.testing.scenes import room_scene
from polo.types import EpisodeTruth, GridSpec2D, Pose, Surface

CAM = camera()
TABLE = Surface(instance_id=10, xmin=1.0, ymin=0.5, xmax=2.0, ymax=1.3, z=0.75)


def tracker(truth: EpisodeTruth, **kw) -> CoverageTracker:
    """A tracker as the eval runner builds it (``runner.checked_distance``), ``kw`` replaced."""
    kw.setdefault("checked_distance", config_node("runner")["checked_distance"])
    return CoverageTracker(truth=truth, camera=CAM, **kw)


def _truth() -> EpisodeTruth:
    grid = GridSpec2D(origin_x=-4.0, origin_y=-4.0, resolution=0.05, ny=160, nx=160)
    xs, ys = grid.cell_to_world(*np.meshgrid(np.arange(160), np.arange(160), indexing="ij"))
    floor = (np.abs(xs) < 3.0) & (np.abs(ys) < 3.0)
    z = np.zeros(grid.shape, bool)
    return EpisodeTruth(
        grid=grid,
        navigable=floor.copy(),
        floor=floor,
        success_region=z,
        geodesic=np.full(grid.shape, np.inf),
        goal_instance_ids=(30,),
        goal_positions=np.array([[1.5, 0.9, 0.8]]),
        promising_surfaces=(TABLE,),
    )


def test_explored_area_monotone_and_bounded():
    truth = _truth()
    scene = room_scene()
    cov = tracker(truth)
    for k in range(12):
        cov.update(scene.render(Pose(-1.0, -1.0, k * math.pi / 6), CAM, step=k))
    curve = np.array(cov.explored_curve)
    assert len(curve) == 12 and (np.diff(curve) >= 0).all()
    house = truth.floor.sum() * truth.grid.resolution**2
    assert curve[0] > 1.0 and curve[-1] > curve[0]
    assert curve[-1] <= house + 1e-9
    assert cov.explored_area == pytest.approx(curve[-1])
    # nothing outside the floor counts, and rays stop at the walls (the outside stays unseen)
    seen = cov.seen_2d
    gy, gx = truth.grid.world_to_cell(3.5, 3.5)
    assert not seen[gy, gx]


def test_exact_and_coarse_marking_agree():
    truth = _truth()
    scene = room_scene()
    a = tracker(truth, carve_levels=0)
    b = tracker(truth)
    for k in range(4):
        obs = scene.render(Pose(-1.0, -1.0, k * 1.3), CAM, step=k)
        a.update(obs)
        b.update(obs)
    assert b.explored_area == pytest.approx(a.explored_area, rel=0.01)


def test_checked_area_needs_a_close_look():
    truth = _truth()
    scene = room_scene()
    cov = tracker(truth, checked_distance=1.5)
    far = Pose(-2.0, 0.9, 0.0)  # ~3 m from the table, facing it
    cov.update(scene.render(far, CAM))
    assert cov.checked_area == 0.0
    near = Pose(0.4, 0.9, 0.0)
    cov.update(scene.render(near, CAM))
    assert 0.05 < cov.checked_area <= TABLE.area + 1e-9
    assert cov.checked_curve == [0.0, cov.checked_area]
    # looking again adds nothing new from the same place
    cov.update(scene.render(near, CAM))
    assert cov.checked_curve[-1] == cov.checked_curve[-2]
    # a wider checked distance checks more from the far pose
    wide = tracker(truth, checked_distance=4.0)
    wide.update(scene.render(far, CAM))
    assert wide.checked_area > 0.0


def test_no_surfaces_and_bad_param():
    truth = _truth()
    truth.promising_surfaces = ()
    cov = tracker(truth)
    cov.update(room_scene().render(Pose(0.0, 0.0, 0.0), CAM))
    assert cov.checked_area == 0.0 and cov.explored_area > 0
    from polo.errors import ConfigError

    with pytest.raises(ConfigError, match="checked_distance"):
        tracker(truth, checked_distance=0)
