"""Voxel3DMapper: carving, eq. (2) log-odds updates, likelihood semantics, derived views."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from polo.errors import ConfigError
from polo.geometry import camera_position, pixel_rays_world
from polo.mapping import Voxel3DMapper
from polo.mapping.likelihood import logit
from polo.testing import camera, make
from polo.testing.scenes import BoxScene, room_scene
from polo.types import Detection, Mapper, MapView, Observation, Pose, ScoringGrid

CAM = camera()
TINY = camera(width=1, height=1, max_depth=3.0)


def mapper(**kw) -> Voxel3DMapper:
    """The mapper of ``mapper=voxel3d`` with ``kw`` replaced."""
    return make("mapper", **kw)


def likelihood(**kw):
    """``mapper.likelihood`` of ``mapper=voxel3d`` with ``kw`` replaced."""
    return make("mapper.likelihood", **kw)


def small_mapper(**kw) -> Voxel3DMapper:
    kw.setdefault("extent_x", 8.0)
    kw.setdefault("extent_y", 8.0)
    return mapper(**kw)


def voxel_of(m: Voxel3DMapper, p) -> tuple[int, int, int]:
    g = m.grid3d
    p = np.asarray(p, float)
    ix = int(math.floor((p[0] - g.origin_x) / g.voxel_size))
    iy = int(math.floor((p[1] - g.origin_y) / g.voxel_size))
    iz = int(math.floor((p[2] - g.origin_z) / g.voxel_size))
    return iz, iy, ix


def one_ray(depth: float, pose=Pose(0.0, 0.0, 0.3), step: int = 0) -> Observation:
    return Observation(
        depth=np.array([[depth]], np.float32),
        instance_ids=np.zeros((1, 1), np.int32),
        pose=pose,
        step=step,
    )


def test_protocols():
    m = mapper()
    assert isinstance(m, Mapper) and isinstance(m, MapView)


def test_config_errors_name_key():
    with pytest.raises(ConfigError, match="mapper.voxel_size"):
        mapper(voxel_size=-1)
    with pytest.raises(ConfigError, match="mapper.p0"):
        mapper(p0=1.5)
    with pytest.raises(ConfigError, match="mapper.likelihood.far_distance"):
        likelihood(close_distance=2.0, far_distance=1.0)
    # a close look must lower p: "checked" likelihoods at or above the prior are refused
    with pytest.raises(ConfigError, match="mapper.likelihood.p_recp_checked"):
        mapper(p0=0.001, likelihood=likelihood(p_recp_checked=0.01))
    mapper(p0=0.1, p_min=0.001, likelihood=likelihood(
        p_recp_checked=0.02, p_background_close=0.02))  # the old calibration stays expressible


def test_grid_centred_on_start_pose():
    m = mapper()
    m.reset(Pose(3.2, -1.7, 0.0), CAM, None)
    g = m.grid3d
    assert g.shape == (30, 800, 800)
    assert math.isclose(g.origin_x + g.nx * g.voxel_size / 2, 3.2)
    assert math.isclose(g.origin_y + g.ny * g.voxel_size / 2, -1.7)


def test_carving_free_along_ray_and_end_voxel_occupied():
    m = small_mapper(carve_levels=0)
    pose = Pose(0.0, 0.0, 0.3)
    m.reset(pose, TINY, None)
    d = 2.0
    m.update(one_ray(d, pose), None)
    origin, rays = pixel_rays_world(pose, TINY)
    end = origin + rays[0, 0] * d
    state = m.state()
    e = voxel_of(m, end)
    assert state[e] == ScoringGrid.OCCUPIED
    seen = set()
    for t in np.linspace(0.0, d, 4000):
        v = voxel_of(m, origin + rays[0, 0] * t)
        if v != e:
            seen.add(v)
    assert len(seen) > 30
    assert all(state[v] == ScoringGrid.FREE for v in seen)
    assert (state == ScoringGrid.OCCUPIED).sum() == 1
    assert (state == ScoringGrid.FREE).sum() == len(seen)  # nothing else touched
    # explored columns include the camera's and the end's
    ex, grid = m.explored_2d()
    assert ex[e[1], e[2]] and ex[voxel_of(m, origin)[1:]]


def test_no_return_carves_to_max_range_only():
    m = small_mapper(carve_levels=0)
    pose = Pose(0.0, 0.0, 0.0)
    cam = camera(width=1, height=1, max_depth=1.0, tilt_deg=0.0)
    m.reset(pose, cam, None)
    m.update(one_ray(np.inf, pose), None)
    st_ = m.state()
    assert (st_ == ScoringGrid.OCCUPIED).sum() == 0
    free = np.argwhere(st_ == ScoringGrid.FREE)
    xs = m.grid3d.origin_x + (free[:, 2] + 0.5) * m.grid3d.voxel_size
    assert xs.max() == pytest.approx(1.0, abs=0.05)  # up to max_depth and no further


def test_points_outside_grid_are_dropped():
    m = small_mapper(extent_x=2.0, extent_y=2.0, carve_levels=0)
    pose = Pose(0.0, 0.0, 0.0)
    cam = camera(width=4, height=4, tilt_deg=0.0, max_depth=10.0)
    m.reset(pose, cam, None)
    depth = np.full((4, 4), 5.0, np.float32)  # hits 5 m away, grid ends at 1 m
    m.update(Observation(depth, np.zeros((4, 4), np.int32), pose), None)
    st_ = m.state()
    assert (st_ == ScoringGrid.OCCUPIED).sum() == 0
    assert (st_ == ScoringGrid.FREE).sum() > 0
    # above the grid top as well (camera looking up from inside)
    cam_up = camera(width=4, height=4, tilt_deg=60.0, max_depth=10.0)
    m.reset(pose, cam_up, None)
    m.update(Observation(depth, np.zeros((4, 4), np.int32), pose), None)
    assert (m.state() == ScoringGrid.OCCUPIED).sum() == 0


def test_floor_hits_land_in_layer_zero_and_are_not_obstacles():
    m = small_mapper()
    scene = BoxScene()  # floor only
    pose = Pose(0.0, 0.0, 0.0)
    m.reset(pose, CAM, None)
    m.update(scene.render(pose, CAM), None)
    st_ = m.state()
    occ = np.argwhere(st_ == ScoringGrid.OCCUPIED)
    assert len(occ) > 100 and (occ[:, 0] == 0).all()
    nav, _ = m.navigable_2d()
    assert nav.all()


def _eq2_reference(l0, deltas, lmin, lmax):
    l = l0
    for d in deltas:
        l = min(max(l + d, lmin), lmax)
    return l


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.5, 2.55)),
        min_size=1,
        max_size=8,
    ),
    st.sampled_from([0.05, 0.1, 0.3]),
)
def test_log_odds_equals_closed_form_of_eq2(seq, p0):
    """l_t = clamp(l_{t-1} + logit(p(v|o_t)) - logit(p0)) for a voxel hit in every frame."""
    like = likelihood()
    m = small_mapper(
        extent_x=8.0,
        extent_y=8.0,
        p0=p0,
        no_goal_cap=1.0,
        goal_support_px=0,
        detected_miss_scale=1.0,  # eq. 2 as written (protocol v12 weighs such misses less)
        p_min=1e-4,
        p_max=1 - 1e-4,
        likelihood=like,
    )
    pose = Pose(0.0, 0.0, 0.0)
    m.reset(pose, TINY, None)
    origin, rays = pixel_rays_world(pose, TINY)
    deltas = []
    vox = None
    for k, (sg, sr, d) in enumerate(seq):
        end = origin + rays[0, 0] * d
        g = m.grid3d
        cells = (end - [g.origin_x, g.origin_y, g.origin_z]) / g.voxel_size
        # an end point on a voxel face along the ray (1.31 m - 0.62 m x sin 30 deg = 1.0 m) is on
        # either side by rounding: not a case of eq. 2 (y stays on the camera's cell centre line)
        assume(np.all(np.abs(cells[[0, 2]] - np.round(cells[[0, 2]])) > 1e-6))
        v = voxel_of(m, end)
        if vox is None:
            vox = v
        if v != vox:  # keep observing the same voxel: reuse the first depth
            d = seq[0][2]
        dist = d * float(np.linalg.norm(rays[0, 0]))
        det = Detection(np.full((1, 1), sg, np.float32), np.full((1, 1), sr, np.float32))
        m.update(one_ray(d, pose, step=k), det)
        deltas.append(
            float(like.log_ratio(np.array([sg]), np.array([sr]), np.array([dist]), p0)[0])
        )
    l0 = float(logit(p0))
    ref = _eq2_reference(l0, deltas, float(logit(1e-4)), float(logit(1 - 1e-4)))
    assert m.log_odds_prob[vox] == pytest.approx(ref, abs=2e-4)
    # a custom likelihood callable: increments are logit(p) - logit(p0)
    m2 = small_mapper(
        p0=p0, no_goal_cap=1.0, goal_support_px=0,
        likelihood=lambda sg, sr, d, p0_: np.full(np.shape(sg), 0.6),
    )
    m2.reset(pose, TINY, None)
    for k in range(len(seq)):
        m2.update(one_ray(seq[0][2], pose, step=k), Detection(np.zeros((1, 1)), np.zeros((1, 1))))
    v2 = voxel_of(m2, origin + rays[0, 0] * seq[0][2])
    expect = l0 + len(seq) * (float(logit(0.6)) - l0)
    expect = min(max(expect, float(logit(0.001))), float(logit(0.999)))
    assert m2.log_odds_prob[v2] == pytest.approx(expect, abs=1e-3)


def _table_scene():
    s = BoxScene()
    s.add((1.0, -0.5, 0.0), (2.0, 0.5, 0.75), 10)
    return s


def _top_voxels(m: Voxel3DMapper, x1: float = 1.95, x0: float = 1.05) -> np.ndarray:
    """Relative log-odds of occupied voxels of the table top layer (z 0.70-0.75), x0 <= x < x1."""
    g = m.grid3d
    iz = int(0.72 / g.voxel_size)
    iy0, ix0 = voxel_of(m, (x0, -0.45, 0))[1:]
    iy1, ix1 = voxel_of(m, (x1, 0.45, 0))[1:]
    occ = m.log_odds_occ[iz, iy0:iy1, ix0:ix1] > 0
    return m.log_odds_prob[iz, iy0:iy1, ix0:ix1][occ]


def test_goal_detection_raises_and_negative_evidence_lowers():
    scene = _table_scene()
    pose = Pose(0.2, 0.0, 0.0)
    obs = scene.render(pose, CAM)
    on_table = obs.instance_ids == 10
    m = small_mapper()
    l0 = m.l0
    # close look, no detection: the near part of the top (< ~1.3 m from the camera) is checked
    # -> lower; its far part is seen beyond likelihood.close_distance -> raised
    m.reset(pose, CAM, None)
    m.update(obs, Detection(np.zeros_like(obs.depth), on_table.astype(np.float32)))
    top = _top_voxels(m, x1=1.35)
    assert top.size > 20 and (top < l0).all()
    far = _top_voxels(m, x0=1.75)
    assert far.size > 5 and (far > l0).all()
    # close look with the goal detected on the table: raise
    m.reset(pose, CAM, None)
    det = Detection(on_table.astype(np.float32) * 0.9, on_table.astype(np.float32))
    m.update(obs, det)
    top = _top_voxels(m)
    assert (top > l0 + 1.0).all()
    m.update(obs, det)  # a second frame of the same detection: found
    p, xyz = m.max_goal_probability()
    assert p > 0.5 and 1.0 <= xyz[0] <= 2.0 and xyz[2] < 0.8


def _goal_on_table():
    """A frame of the table scene and a goal's pixels on it: (pose, obs, table mask, goal mask)
    (the goal a 7-pixel-wide band of the table's pixels, mid-image)."""
    pose = Pose(0.2, 0.0, 0.0)
    obs = _table_scene().render(pose, CAM)
    on_table = obs.instance_ids == 10
    cols = np.arange(obs.depth.shape[1])
    goal_px = on_table & (np.abs(cols - obs.depth.shape[1] // 2) <= 3)[None, :]
    return pose, obs, on_table, goal_px


def _step_on(m: Voxel3DMapper, obs, det: Detection, px: np.ndarray) -> np.ndarray:
    """The change of relative log-odds ``m.update(obs, det)`` makes on the voxels ``px`` hit."""
    before = m.log_odds_prob_relative.copy()
    m.update(obs, det)
    hit = np.unique(m._hit_vox[px.reshape(-1)])
    return (m.log_odds_prob_relative - before).reshape(-1)[hit[hit >= 0]]


def test_a_goal_seen_while_the_receptacle_is_missed_is_no_evidence_under_ignore():
    """"X on Y" with a frame that missed the receptacle: the goal pixels lack support.
    ``unsupported_goal=checked`` counts them as a surface seen without the goal (lowered);
    ``ignore`` leaves the voxels they hit unchanged that frame, while the rest of the surface is
    still checked; a supported detection raises the voxels under both."""
    pose, obs, on_table, goal_px = _goal_on_table()
    assert goal_px.sum() > 10
    missed = Detection(goal_px.astype(np.float32) * 0.9, np.zeros_like(obs.depth))
    both = Detection(goal_px.astype(np.float32) * 0.9, on_table.astype(np.float32))
    out = {}
    for rule in ("checked", "ignore"):
        m = small_mapper(unsupported_goal=rule)
        m.reset(pose, CAM, None)
        m.update(obs, missed)
        rel = m.log_odds_prob_relative
        hit = np.unique(m._hit_vox[goal_px.reshape(-1)])
        hit = hit[hit >= 0]
        out[rule] = rel.reshape(-1)[hit]
        near = _top_voxels(m, x1=1.35)
        assert near.size > 20 and (near <= m.l0 + 1e-6).all()  # the rest of the top: checked
        m.update(obs, both)
        assert (m.log_odds_prob_relative.reshape(-1)[hit] > 1.0).all()
    assert (out["checked"] < 0.0).all()
    assert (out["ignore"] == 0.0).all()
    with pytest.raises(ConfigError, match="unsupported_goal"):
        small_mapper(unsupported_goal="drop")


def test_support_memory_lets_a_receptacle_seen_in_an_earlier_frame_support_the_goal():
    """A goal detection in a frame whose detector missed the receptacle is evidence under
    ``support_memory`` when an earlier frame detected the surface under it, and is no evidence
    without that memory or without the earlier frame (``unsupported_goal=ignore``)."""
    pose, obs, on_table, goal_px = _goal_on_table()
    table_only = Detection(np.zeros_like(obs.depth), on_table.astype(np.float32))
    missed = Detection(goal_px.astype(np.float32) * 0.9, np.zeros_like(obs.depth))
    step = {}
    for memory, earlier in ((0.0, True), (0.15, True), (0.15, False)):
        m = small_mapper(unsupported_goal="ignore", support_memory=memory)
        m.reset(pose, CAM, None)
        if earlier:
            m.update(obs, table_only)
        step[memory, earlier] = _step_on(m, obs, missed, goal_px)
        assert step[memory, earlier].size > 5
    assert (step[0.0, True] == 0).all()  # no memory: the frame is no evidence
    assert (step[0.15, True] > 0).all()  # remembered support: a goal detection raises them
    assert (step[0.15, False] == 0).all()  # nothing remembered: no evidence
    for bad in (-0.1, 2.0):
        with pytest.raises(ConfigError, match="support_memory"):
            small_mapper(support_memory=bad)


def test_support_memory_frames_and_share_need_the_receptacle_seen_often_enough():
    """A surface detected as receptacle in one frame of many (a mislabel) supports nothing
    under ``support_memory_frames=2`` / ``support_memory_share``; one detected in most of the
    frames that hit it does."""
    pose, obs, on_table, goal_px = _goal_on_table()
    table = Detection(np.zeros_like(obs.depth), on_table.astype(np.float32))
    nothing = Detection(np.zeros_like(obs.depth), np.zeros_like(obs.depth))
    missed = Detection(goal_px.astype(np.float32) * 0.9, np.zeros_like(obs.depth))

    def raised(frames, **kw):
        m = small_mapper(unsupported_goal="ignore", support_memory=0.15, **kw)
        m.reset(pose, CAM, None)
        for det in frames:
            m.update(obs, det)
        step = _step_on(m, obs, missed, goal_px)
        assert step.size > 5 and ((step > 0).all() or (step == 0).all())
        return bool((step > 0).all())

    assert raised([table])  # one frame is enough by default
    assert not raised([table], support_memory_frames=2)
    assert raised([table, table], support_memory_frames=2)
    assert raised([table, table, nothing, nothing], support_memory_share=0.34)
    assert not raised([table, table, *[nothing] * 6], support_memory_share=0.34)
    with pytest.raises(ConfigError, match="support_memory_frames"):
        small_mapper(support_memory_frames=0)
    with pytest.raises(ConfigError, match="support_memory_share"):
        small_mapper(support_memory_share=1.0)


def test_a_miss_on_a_voxel_that_had_a_goal_detection_weighs_detected_miss_scale():
    scene = _table_scene()
    pose = Pose(0.2, 0.0, 0.0)
    obs = scene.render(pose, CAM)
    on_table = (obs.instance_ids == 10).astype(np.float32)
    found = Detection(on_table * 0.9, on_table)
    miss = Detection(np.zeros_like(on_table), on_table)
    step, ok = {}, None
    for scale in (1.0, 0.1):
        m = small_mapper(detected_miss_scale=scale)
        m.reset(pose, CAM, None)
        m.update(obs, found)
        before = m.log_odds_prob_relative.copy()
        m.update(obs, miss)
        step[scale] = m.log_odds_prob_relative - before
        good = (before > 1.0) & (m.log_odds_prob_relative > m.dl_min)  # detected, not clamped
        ok = good if ok is None else ok & good
    lower = ok & (step[1.0] < 0)  # the close part of the top: a miss lowers it
    assert lower.sum() > 20
    assert step[0.1][lower] == pytest.approx(0.1 * step[1.0][lower], rel=1e-4, abs=1e-5)
    raise_ = ok & (step[1.0] > 0)  # the far part, raised as a receptacle: unchanged
    assert raise_.sum() > 5 and np.array_equal(step[0.1][raise_], step[1.0][raise_])
    # a surface that never showed the goal is checked as before
    m = small_mapper(detected_miss_scale=0.1)
    m.reset(pose, CAM, None)
    m.update(obs, miss)
    assert (_top_voxels(m, x1=1.35) < m.l0).all()
    with pytest.raises(ConfigError, match="detected_miss_scale"):
        small_mapper(detected_miss_scale=0.0)


def test_table_top_from_far_rises_then_falls_after_close_look():
    scene = _table_scene()
    far, near = Pose(-2.5, 0.0, 0.0), Pose(0.3, 0.0, 0.0)
    m = small_mapper()
    l0 = m.l0
    m.reset(far, CAM, None)
    obs = scene.render(far, CAM)
    recp = (obs.instance_ids == 10).astype(np.float32)
    for _k in range(3):
        m.update(obs, Detection(np.zeros_like(recp), recp))
    top_far = _top_voxels(m)
    assert top_far.size > 5 and (top_far > l0).all()
    # the cap keeps far receptacle evidence below a found goal
    assert (top_far <= float(logit(0.5)) + 1e-5).all()
    obs2 = scene.render(near, CAM)
    recp2 = (obs2.instance_ids == 10).astype(np.float32)
    for _ in range(2):
        m.update(obs2, Detection(np.zeros_like(recp2), recp2))
    assert (_top_voxels(m) < l0).mean() > 0.9


def test_known_free_reports_zero_unknown_p0():
    m = small_mapper()
    pose = Pose(0.0, 0.0, 0.0)
    m.reset(pose, CAM, None)
    obs = _table_scene().render(pose, CAM)
    m.update(obs, Detection(np.zeros_like(obs.depth), np.zeros_like(obs.depth)))
    p = m.probability()
    st_ = m.state()
    assert (p[st_ == ScoringGrid.FREE] == 0).all()
    assert np.allclose(p[st_ == ScoringGrid.UNKNOWN], m.p0)


def _handmade() -> Voxel3DMapper:
    m = small_mapper(extent_x=4.0, extent_y=4.0)
    m.reset(Pose(0.0, 0.0, 0.0), CAM, None)
    occ, dp = m.log_odds_occ, m.log_odds_prob_relative
    # block (kz=1, jy=10, jx=10): one occupied sub-voxel (p=0.8), one free, rest unknown
    occ[2, 20, 20] = 2.0
    dp[2, 20, 20] = float(logit(0.8)) - m.l0
    occ[3, 21, 21] = -1.0
    dp[3, 21, 21] = 3.0  # a free voxel's probability never shows
    # block (kz=0, jy=12, jx=12): free sub-voxels only
    occ[0, 24, 24] = -1.0
    occ[1, 25, 25] = -1.0
    # block (kz=2, jy=14, jx=14): two occupied, max p wins
    occ[4, 28, 28] = 1.0
    dp[4, 28, 28] = float(logit(0.3)) - m.l0
    occ[5, 29, 29] = 1.0
    dp[5, 29, 29] = float(logit(0.6)) - m.l0
    m._explored[:] = (occ != 0).any(axis=0)  # the invariant update() keeps
    return m


def test_scoring_grid_pooling_semantics_and_alignment():
    m = _handmade()
    g = m.grid3d
    res = 0.1
    cx, cy = g.origin_x + 10.5 * res, g.origin_y + 10.5 * res  # centre of 10 cm cell (10, 10)
    sg = m.scoring_grid(cx, cy, size=32)
    assert sg.state.shape == (15, 32, 32) and sg.prob.dtype == np.float32
    assert sg.grid.resolution == pytest.approx(0.1)
    c = 16  # the centre cell has index size // 2
    assert sg.state[1, c, c] == ScoringGrid.OCCUPIED and sg.prob[1, c, c] == pytest.approx(0.8)
    assert sg.state[0, c + 2, c + 2] == ScoringGrid.FREE and sg.prob[0, c + 2, c + 2] == 0.0
    assert sg.state[2, c + 4, c + 4] == ScoringGrid.OCCUPIED
    assert sg.prob[2, c + 4, c + 4] == pytest.approx(0.6)
    assert sg.state[5, c, c] == ScoringGrid.UNKNOWN and sg.prob[5, c, c] == pytest.approx(m.p0)
    # the crop's cell (c, c) is the world cell containing the centre
    iy, ix = sg.grid.world_to_cell(cx, cy)
    assert (int(iy), int(ix)) == (c, c)
    # crops at different centres agree where they overlap
    sg2 = m.scoring_grid(cx + 0.73, cy - 0.41, size=32)
    oy = int(round((sg2.grid.origin_y - sg.grid.origin_y) / res))
    ox = int(round((sg2.grid.origin_x - sg.grid.origin_x) / res))
    a = sg.state[:, max(oy, 0) : 32 + min(oy, 0), max(ox, 0) : 32 + min(ox, 0)]
    b = sg2.state[:, max(-oy, 0) : 32 + min(-oy, 0), max(-ox, 0) : 32 + min(-ox, 0)]
    assert a.size > 0 and np.array_equal(a, b)
    # cells outside the global grid are unknown with p0
    out = m.scoring_grid(g.origin_x - 5.0, g.origin_y - 5.0, size=16)
    assert (out.state == ScoringGrid.UNKNOWN).all() and np.allclose(out.prob, m.p0)


def test_polonet_input_values():
    m = _handmade()
    g = m.grid3d
    cx, cy = g.origin_x + 1.05, g.origin_y + 1.05
    x = m.polonet_input(cx, cy, 192)
    assert x.shape == (15, 192, 192) and x.dtype == np.float32
    c = 96
    assert x[1, c, c] == pytest.approx(0.8)
    assert x[0, c + 2, c + 2] == 0.0
    assert x[5, c, c] == -1.0
    vals = np.unique(x)
    assert np.isclose(vals[:, None], [-1.0, 0.0, 0.8, 0.6], atol=1e-6).any(axis=1).all()


def test_room_views_and_coarse_carving_agrees_with_exact():
    scene = room_scene()
    poses = [Pose(-1.5, -1.0, 0.5 + 1.1 * k) for k in range(4)]
    maps = {}
    for lv in (0, 3):
        m = mapper(carve_levels=lv, extent_x=12.0, extent_y=12.0)
        m.reset(poses[0], CAM, None)
        for k, p in enumerate(poses):
            obs = scene.render(p, CAM, step=k)
            m.update(obs, Detection(np.zeros_like(obs.depth), np.zeros_like(obs.depth)))
        maps[lv] = m
    a, b = maps[0].state(), maps[3].state()
    both = (a > 0) & (b > 0)
    # coarse carving only leaves a few voxels unknown; where both know, they agree
    assert (a[both] == b[both]).mean() > 0.999
    assert (b > 0).sum() > 0.98 * (a > 0).sum()
    m = maps[3]
    ex, grid = m.explored_2d()
    nav, _ = m.navigable_2d()
    fr, _ = m.frontiers_2d()
    assert ex.shape == nav.shape == fr.shape == grid.shape
    assert 5.0 < ex.sum() * grid.resolution**2 < 36.5
    assert (fr <= (ex & nav)).all() and fr.sum() > 0
    # the table (id 10) footprint is mostly obstacle (columns between sparse far hits on the top
    # stay unknown, hence traversable), the open floor in front of the camera is not
    iy0, ix0 = grid.world_to_cell(1.0, 0.5)
    iy1, ix1 = grid.world_to_cell(2.0, 1.3)
    foot = ~nav[iy0:iy1, ix0:ix1]
    assert foot.mean() > 0.3, foot.mean()
    iy, ix = grid.world_to_cell(-0.5, -0.5)
    assert nav[iy, ix]
    xyz, p = m.occupied_voxels(max_points=500)
    assert xyz.shape == (500, 3) and p.shape == (500,)
    cam = camera_position(poses[0], CAM)
    assert np.all(np.abs(xyz[:, :2] - cam[:2]) < 6.2)


def test_camera_rotation_is_orthonormal_and_matches_the_cross_product():
    """The written-out ``down = forward x right`` gives np.cross's bits, and the reused matrix of
    the last pose is a copy (callers may modify what they get)."""
    import math

    from polo.geometry import camera_rotation

    rng = np.random.default_rng(3)
    for yaw, tilt in [(0.0, -30.0), (math.pi, 0.0), (-math.pi / 2, -90.0)] + [
        (float(y), float(t)) for y, t in zip(rng.uniform(-7, 7, 200), rng.uniform(-90, 90, 200),
                                             strict=True)
    ]:
        rot = camera_rotation(yaw, tilt)
        t = math.radians(tilt)
        c, s = math.cos(yaw), math.sin(yaw)
        forward = np.array([c * math.cos(t), s * math.cos(t), math.sin(t)])
        right = np.array([s, -c, 0.0])
        ref = np.stack([right, np.cross(forward, right), forward], axis=1)
        assert rot.tobytes() == ref.tobytes()
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
        rot[:] = 0.0  # a caller's edit does not leak into the next call
        assert camera_rotation(yaw, tilt).tobytes() == ref.tobytes()


def test_max_goal_probability_equals_brute_force_over_occupied_voxels():
    """The incremental argmax (dirty columns refreshed in one pass) gives the highest p over
    the occupied voxels, and the first such voxel in (y, x) order, frame after frame."""
    scene = _table_scene()
    m = small_mapper()
    rng = np.random.default_rng(5)
    m.reset(Pose(-2.0, 0.0, 0.0), CAM, None)
    for k in range(6):
        pose = Pose(-2.0 + 0.5 * k, 0.3 * math.sin(k), 0.2 * k - 0.5)
        obs = scene.render(pose, CAM)
        recp = (obs.instance_ids == 10).astype(np.float32)
        goal = recp * rng.uniform(0.0, 0.95)
        m.update(obs, Detection(goal.astype(np.float32), recp))
        p, xyz = m.max_goal_probability()
        occ = m.log_odds_occ > m.thr_occ
        logits = np.where(occ, m.log_odds_prob_relative, -np.inf)
        col = logits.max(axis=0)
        if not np.isfinite(col).any():
            assert p == 0.0 and np.isnan(xyz).all()
            continue
        iy, ix = np.unravel_index(int(np.argmax(col)), col.shape)
        iz = int(np.argmax(logits[:, iy, ix]))
        assert p == pytest.approx(1.0 / (1.0 + math.exp(-(float(col[iy, ix]) + m.l0))), rel=1e-12)
        np.testing.assert_allclose(xyz, m.grid3d.voxel_centres(iz, iy, ix))
