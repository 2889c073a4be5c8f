"""Scorers: fast == brute-force reference, symmetry, an independent
ray caster (Open3D), beta behaviour, validation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from polo.errors import ConfigError
from polo.scoring import PoloScorer, project_to_floor, sample_candidates
from polo.scoring.kernels import visible_mask
from polo.scoring.rayset import azimuth_directions, build_traces
from polo.scoring.reference import first_hits, line_of_sight_set, reference_sums, visible_set
from polo.testing import make
from polo.testing.grids import exposed_faces
from polo.types import GridSpec2D, ScoringGrid

U, F, O = ScoringGrid.UNKNOWN, ScoringGrid.FREE, ScoringGrid.OCCUPIED


def polo(**kw) -> PoloScorer:
    """The scorer of ``scorer=polo`` (POLo exact) with ``kw`` replaced."""
    return make("scorer", ["+scorer=polo"], **kw)


def polo_2d(**kw):
    return make("scorer", ["+scorer=polo_2d"], **kw)


def gain(**kw):
    return make("scorer", ["+scorer=gain"], **kw)


def max_prob(**kw):
    return make("scorer", ["+scorer=max_prob"], **kw)


def make_grid(state: np.ndarray, prob: np.ndarray | None = None, res: float = 0.1) -> ScoringGrid:
    state = np.asarray(state, np.int8)
    if prob is None:
        prob = np.where(state == U, 0.02, np.where(state == O, 0.05, 0.0))
    z, y, x = state.shape
    return ScoringGrid(
        state=state, prob=np.asarray(prob, np.float32), grid=GridSpec2D(0.0, 0.0, res, y, x)
    )


def fast_visible(scorer: PoloScorer, grid: ScoringGrid, cands: np.ndarray) -> np.ndarray:
    tr = build_traces(scorer.rayset(grid))
    return visible_mask(
        grid.state,
        cands[:, 0].copy(),
        cands[:, 1].copy(),
        tr.offsets,
        tr.n_steps,
        tr.cover,
        tr.column_cover,
        tr.layer_order,
        np.uint64(tr.full_mask),
    )


def room(n: int = 40, z: int = 15) -> ScoringGrid:
    """4 m x 4 m room: walls with a 1 m door, a table (top 0.7-0.8 m on legs), a low box."""
    s = np.full((z, n, n), F, np.int8)
    s[:, [0, -1], :] = O
    s[:, :, [0, -1]] = O
    s[:, 0, 15:25] = F  # open door in the south wall
    s[7, 22:30, 8:18] = O  # table top
    for yy, xx in ((22, 8), (22, 17), (29, 8), (29, 17)):
        s[:7, yy, xx] = O
    s[:4, 8:12, 26:33] = O  # box
    s[:, :, 37:] = U  # unexplored strip behind the east side
    s[:, :, -1] = O
    p = np.where(s == U, 0.02, np.where(s == O, 0.05, 0.0))
    p[7, 24:27, 10:13] = 0.9  # a likely cup on the table
    return make_grid(s, p)


@st.composite
def small_cases(draw):
    z = draw(st.integers(1, 6))
    y = draw(st.integers(3, 11))
    x = draw(st.integers(3, 11))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    pu, po = draw(st.floats(0, 0.6)), draw(st.floats(0, 0.4))
    state = rng.choice(
        [U, F, O], size=(z, y, x), p=[pu, 1 - pu - po, po] if pu + po <= 1 else [0.5, 0.1, 0.4]
    )
    prob = np.where(state == F, 0.0, rng.random((z, y, x)))
    prob[state == U] = rng.choice([0.02, 0.7], size=int((state == U).sum()))
    n_az = 4 * draw(st.integers(1, 10))
    n_el = draw(st.integers(1, 14))
    range_m = draw(st.floats(0.15, 1.6))
    cam = draw(st.floats(0.02, 0.1 * z + 0.15))
    delta = draw(st.sampled_from([0.0, 0.3, 0.5, 1.0]))
    k = draw(st.integers(1, 4))
    cands = np.stack([rng.integers(0, y, k), rng.integers(0, x, k)], 1)
    return (
        make_grid(state, prob),
        cands,
        dict(n_azimuth=n_az, n_elevation=n_el, range_m=range_m, camera_height=cam, delta=delta),
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_cases())
def test_fast_matches_reference(case):
    grid, cands, kw = case
    scorer = polo(**kw)
    rs = scorer.rayset(grid)
    ref = reference_sums(grid, cands, rs, kw["delta"])
    vis = fast_visible(scorer, grid, cands)
    for i, (iy, ix) in enumerate(cands):
        assert set(map(tuple, np.argwhere(vis[i]))) == visible_set(grid, iy, ix, rs)
    for backend in ("numba", "torch"):
        got = polo(backend=backend, **kw).visibility(grid, cands)
        np.testing.assert_allclose(got[0], ref[0], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got[1], ref[1], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(got[2], ref[2])
    # the count-only pass (Max Coverage) counts exactly the reference's UNKNOWN voxels
    counts = scorer.visibility(grid, cands, with_sums=False)
    np.testing.assert_array_equal(counts[2], ref[2])
    assert not counts[0].any() and not counts[1].any()


def _agent_like_grid(z: int, n: int, seed: int) -> ScoringGrid:
    """What an agent's map looks like early on: mostly UNKNOWN, a mapped patch around the agent
    with an occupied floor layer, a few obstacles of mixed heights, varied probabilities."""
    rng = np.random.default_rng(seed)
    s = np.full((z, n, n), U, np.int8)
    c = n // 2
    s[:, c - 3 : c + 4, c - 4 : c + 3] = F
    s[0, c - 3 : c + 4, c - 4 : c + 3] = O  # the floor where it is mapped
    s[: z // 2, c + 2, c - 2 : c + 1] = O  # a low box
    s[:, c - 3, c + 1] = O  # a pole
    s[z - 1, rng.integers(0, n, 4), rng.integers(0, n, 4)] = O
    s[rng.random(s.shape) < 0.02] = O
    p = np.where(s == U, 0.02, np.where(s == O, 0.05, 0.0))
    p[rng.random(s.shape) < 0.05] = 0.8
    p[s == F] = np.where(rng.random(int((s == F).sum())) < 0.1, 0.3, 0.0)
    return make_grid(s, p)


@pytest.mark.parametrize("z,seed", [(7, 0), (7, 1), (20, 2)])
def test_fast_matches_reference_on_agent_like_maps(z, seed):
    """The fast paths of the kernel (columns with and without occupied voxels, before and after
    rays close, more than 16 layers) on the kind of map the agents score."""
    grid = _agent_like_grid(z, 17, seed)
    kw = dict(n_azimuth=32, n_elevation=12, range_m=0.75, camera_height=0.1 * z * 0.7, delta=0.5)
    scorer = polo(**kw)
    cands = np.array([[8, 8], [6, 5], [10, 7], [2, 14]])
    ref = reference_sums(grid, cands, scorer.rayset(grid), kw["delta"])
    got = scorer.visibility(grid, cands)
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got[1], ref[1], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(got[2], ref[2])
    np.testing.assert_array_equal(scorer.visibility(grid, cands, with_sums=False)[2], ref[2])


@settings(max_examples=20, deadline=None)
@given(small_cases())
def test_polo_2d_matches_reference(case):
    grid, cands, kw = case
    kw = {k: v for k, v in kw.items() if k in ("n_azimuth", "range_m", "delta")}
    for backend in ("numba", "torch"):
        scorer = polo_2d(backend=backend, **kw)
        flat = project_to_floor(grid, scorer.floor_is_obstacle, scorer.column_prob)
        ref = reference_sums(flat, cands, scorer.rayset(flat), kw["delta"])
        got = scorer.sums(grid, cands)
        np.testing.assert_allclose(got[0], ref[0], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got[1], ref[1], rtol=1e-9, atol=1e-12)


def test_project_to_floor():
    s = np.full((3, 1, 4), F, np.int8)
    s[:, 0, 0] = U
    s[1, 0, 1] = O
    s[0, 0, 2] = U
    p = np.where(s == U, 0.02, 0.0)
    p[1, 0, 1] = 0.8
    flat = project_to_floor(make_grid(s, p))
    assert flat.state.shape == (1, 1, 4)
    assert list(flat.state[0, 0]) == [U, O, F, F]
    np.testing.assert_allclose(flat.prob[0, 0], [0.02, 0.8, 0.02, 0.0])
    # the floor's own layer (the depth camera hits the floor: the mapper marks it occupied) makes a
    # column occupied only with floor_is_obstacle (the committed POLo-2D rows' behaviour)
    s[0, 0, 3] = O
    assert list(project_to_floor(make_grid(s, p)).state[0, 0]) == [U, O, F, O]
    assert list(project_to_floor(make_grid(s, p), False).state[0, 0]) == [U, O, F, F]


def test_project_to_floor_support_counts_only_where_an_object_can_rest():
    # one column: a shelf of layers 0-2 (its faces raised to 0.5 by far views), free above it
    s = np.full((5, 1, 3), F, np.int8)
    s[0:3, 0, 0] = O
    p = np.zeros(s.shape)
    p[0:2, 0, 0] = 0.5  # vertical faces: an occupied voxel above each
    p[2, 0, 0] = 0.01  # the top surface, checked
    s[0:5, 0, 1] = O  # a full-height column: its top layer has nothing above in the slab
    p[4, 0, 1] = 0.3
    p[0, 0, 1] = 0.9
    s[:, 0, 2] = U
    p[:, 0, 2] = 0.02
    grid = make_grid(s, p)
    np.testing.assert_allclose(project_to_floor(grid).prob[0, 0], [0.5, 0.9, 0.02])
    sup = project_to_floor(grid, column_prob="support")
    np.testing.assert_allclose(sup.prob[0, 0], [0.01, 0.3, 0.02])
    assert list(sup.state[0, 0]) == list(project_to_floor(grid).state[0, 0])  # occupancy as before
    with pytest.raises(ValueError, match="column_prob"):
        project_to_floor(grid, column_prob="mean")
    with pytest.raises(ConfigError, match="agent.scorer.column_prob"):
        polo_2d(column_prob="mean")


def test_polo_2d_floor_option_is_neutral_at_the_committed_rows_value(tmp_path):
    from omegaconf import OmegaConf

    from polo.provenance import config_hash
    from polo.testing import compose_config

    def cfg(*extra):
        return OmegaConf.to_container(compose_config(["agent=polo_2d", *extra], tmp_path),
                                      resolve=True)

    v9 = cfg("protocol=v9")  # up to v9 the floor was an obstacle: the committed v1-v9 rows
    assert v9["agent"]["scorer"]["floor_is_obstacle"] is True
    legacy = {**v9, "agent": {**v9["agent"], "scorer": {
        k: v for k, v in v9["agent"]["scorer"].items()
        if k not in ("floor_is_obstacle", "column_prob")}}}
    assert config_hash(v9) == config_hash(legacy)  # the committed rows keep their hash
    v10 = cfg("protocol=v10")  # from v10 the floor is no obstacle, and that is part of the hash
    assert v10["agent"]["scorer"]["floor_is_obstacle"] is False
    assert config_hash(v10) != config_hash(v9)
    v10_legacy = {**v10, "agent": {**v10["agent"], "scorer": {
        k: v for k, v in v10["agent"]["scorer"].items() if k != "column_prob"}}}
    assert config_hash(v10) == config_hash(v10_legacy)  # the committed v10 row keeps its hash
    v11 = cfg("protocol=v11")  # from v11: the support surfaces' probability
    assert v11["agent"]["scorer"]["column_prob"] == "support"
    assert config_hash(v11) != config_hash(v10)


def test_rotation_by_90_degrees_rotates_the_score_map():
    rng = np.random.default_rng(3)
    s = rng.choice([U, F, O], size=(5, 16, 16), p=[0.25, 0.65, 0.1]).astype(np.int8)
    p = np.where(s == F, 0.0, rng.random(s.shape))
    grid = make_grid(s, p)
    scorer = polo(n_azimuth=48, n_elevation=10, range_m=1.2, camera_height=0.31)
    cells = np.argwhere(np.ones((16, 16), bool))
    base = [m.reshape(16, 16) for m in scorer.visibility(grid, cells)]
    for k in (1, 2, 3):
        rot = make_grid(np.rot90(s, k, axes=(1, 2)).copy(), np.rot90(p, k, axes=(1, 2)).copy())
        got = [m.reshape(16, 16) for m in scorer.visibility(rot, cells)]
        np.testing.assert_allclose(got[0], np.rot90(base[0], k), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(got[1], np.rot90(base[1], k), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(got[2], np.rot90(base[2], k))


def test_azimuths_closed_under_rotation():
    d = azimuth_directions(640)
    q = 160
    np.testing.assert_array_equal(d[q : 2 * q], np.stack([-d[:q, 1], d[:q, 0]], 1) + 0.0)
    np.testing.assert_array_equal(d[0], [1.0, 0.0])


def test_visibility_agrees_with_open3d():
    o3d = pytest.importorskip("open3d")
    grid = room()
    scorer = polo(n_azimuth=96, n_elevation=24, range_m=3.5)
    rs = scorer.rayset(grid)
    verts, tris = exposed_faces(grid.state)
    scene = o3d.t.geometry.RaycastingScene()
    mesh = o3d.t.geometry.TriangleMesh()
    mesh.vertex.positions = o3d.core.Tensor(verts)
    mesh.triangle.indices = o3d.core.Tensor(tris)
    scene.add_triangles(mesh)
    dirs = rs.directions_3d().reshape(-1, 3)
    horiz = np.hypot(dirs[:, 0], dirs[:, 1])
    nz, ny, nx = grid.state.shape
    for iy, ix in ((5, 5), (18, 20), (33, 30), (12, 35)):
        cam = np.array([ix + 0.5, iy + 0.5, rs.camera_height])
        rays = np.concatenate([np.broadcast_to(cam, dirs.shape), dirs], 1).astype(np.float32)
        t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
        t_hit[t_hit * horiz > rs.range_cells] = np.inf  # beyond the (horizontal) range
        pts = cam + np.where(np.isfinite(t_hit), t_hit + 1e-4, 0.0)[:, None] * dirs
        o3d_vox = np.where(np.isfinite(t_hit)[:, None], np.floor(pts[:, ::-1]), -1).astype(int)
        ours = first_hits(grid, iy, ix, rs).reshape(-1, 3)
        same = np.all(o3d_vox == ours, axis=1)
        assert same.mean() >= 0.97, (iy, ix, same.mean())
        # every disagreement is a ray grazing a voxel edge (the exact diagonals pass through
        # voxel corners): the hit point lies on an edge, and both hits are within a voxel
        for r in np.nonzero(~same)[0]:
            assert np.isfinite(t_hit[r]), (iy, ix, r)
            hit = cam + t_hit[r] * dirs[r]
            assert (np.abs(hit - np.round(hit)) < 1e-3).sum() >= 2, (iy, ix, r, hit)
            if ours[r, 0] < 0:  # ours left the grid through the corner o3d grazed
                continue
            lo = ours[r][::-1].astype(float)
            with np.errstate(divide="ignore", invalid="ignore"):
                t0 = (lo - cam) / dirs[r]
                t1 = (lo + 1.0 - cam) / dirs[r]
            t_entry = np.nanmax(np.minimum(t0, t1))
            assert abs(t_entry - t_hit[r]) < 1.0
        # the visible occupied voxels agree as sets (apart from the edge-grazing rays)
        a = {tuple(v) for v in ours if v[0] >= 0}
        b = {tuple(v) for v in o3d_vox if v[0] >= 0}
        assert len(a & b) / len(a | b) >= 0.95
        assert {tuple(v) for v in ours[same] if v[0] >= 0} <= b
        assert {tuple(v) for v in o3d_vox[same] if v[0] >= 0} <= a


def test_ray_set_coverage_against_exact_line_of_sight():
    """The ray set over every elevation (protocol v1's) sees nearly every voxel an exact centre
    line of sight sees (the camera's elevations see fewer by design: tests/test_stall_options)."""
    grid = room(n=30)
    scorer = polo(range_m=3.0, elevation_deg=None)  # scorer=polo's 640 x 64 rays
    cands = np.array([[15, 15], [6, 24]])
    vis = fast_visible(scorer, grid, cands)
    for i, (iy, ix) in enumerate(cands):
        los = line_of_sight_set(grid, iy, ix, scorer.rayset(grid))
        ours = set(map(tuple, np.argwhere(vis[i])))
        recall = len(los & ours) / len(los)
        assert recall >= 0.97, recall


def test_raising_beta_moves_argmax_towards_probable_voxels():
    grid = room()
    scorer = polo(n_azimuth=128, n_elevation=32, range_m=4.0)
    free = (grid.state[:13] != O).all(axis=0) & (grid.state[0] == F)
    cands = np.argwhere(free)
    cost = np.zeros(len(cands))
    explore, exploit = scorer.sums(grid, cands)
    assert exploit.max() > 0
    target = np.array([25.5, 11.5])  # the p = 0.9 patch
    dists = []
    for beta in (0.0, 1.0, 100.0):
        s = scorer.score(grid, cands, cost, beta=beta, lambda_=0.0)
        np.testing.assert_allclose(s, explore + beta * exploit)
        dists.append(np.linalg.norm(cands[np.argmax(s)] + 0.5 - target))
    assert dists[-1] < dists[0]
    assert dists[-1] <= 10.0
    # path cost decays, unreachable scores 0
    s = scorer.score(grid, cands[:3], np.array([0.0, 2.0, np.inf]), beta=1.0, lambda_=0.5)
    np.testing.assert_allclose(s[:2], (explore[:2] + exploit[:2]) * np.exp([0.0, -1.0]))
    assert s[2] == 0.0


def test_gain_and_max_prob():
    grid = room()
    cands = np.array([[20, 30], [20, 5]])
    g = gain(n_azimuth=64, n_elevation=16, range_m=4.0)
    _, _, n_unk = polo(n_azimuth=64, n_elevation=16, range_m=4.0).visibility(grid, cands)
    np.testing.assert_array_equal(g.score(grid, cands, np.zeros(2), 3.0, 0.0), n_unk)
    assert n_unk[0] > n_unk[1] > 0  # the unexplored strip is east
    m = max_prob(reach=1.0)
    cells = np.argwhere(np.ones((40, 40), bool))
    s = m.score(grid, cells, np.zeros(len(cells)), 0.0, 0.0)
    best = cells[s == s.max()]
    assert s.max() == pytest.approx(0.9)
    # every best cell is within reach (10 cells) of the p = 0.9 patch (rows 24-26, cols 10-12)
    gap = np.maximum(np.abs(best - [25, 11]) - 1, 0)
    assert np.all(np.hypot(gap[:, 0], gap[:, 1]) <= 10.0)
    assert max_prob(num_candidates=5).num_candidates == 5


@pytest.mark.parametrize("reach", [0.0, 0.05, 0.34, 1.0, 1.55])
def test_max_prob_row_decomposition_equals_the_disk_filter(reach):
    """The row-by-row disk max of MaxProbScorer is exactly scipy's footprint max filter."""
    from scipy.ndimage import maximum_filter

    rng = np.random.default_rng(int(reach * 100))
    for shape in [(5, 40, 40), (3, 17, 61), (2, 1, 9)]:
        prob = (rng.random(shape) * (rng.random(shape) < 0.05)).astype(np.float32)
        grid = make_grid(np.zeros(shape, np.int8), prob)
        m = max_prob(reach=reach)
        ref = maximum_filter(prob.max(axis=0), footprint=m.disk(grid.grid.resolution),
                             mode="constant", cval=0.0)
        assert m.reach_max(grid).tobytes() == ref.tobytes()


def test_sample_candidates():
    mask = np.zeros((10, 10), bool)
    mask[2:5, 3:8] = True
    a = sample_candidates(mask, 6, np.random.default_rng(0))
    b = sample_candidates(mask, 6, np.random.default_rng(0))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (6, 2) and mask[a[:, 0], a[:, 1]].all() and len({tuple(r) for r in a}) == 6
    assert sample_candidates(mask, 100, np.random.default_rng(0)).shape == (15, 2)
    assert polo(num_candidates=4).select_candidates(mask, np.random.default_rng(1)).shape == (
        4,
        2,
    )
    assert polo().select_candidates(mask, np.random.default_rng(1)).shape == (15, 2)


@pytest.mark.parametrize(
    "kwargs,key",
    [
        (dict(delta=1.5), "scorer.delta"),
        (dict(range_m=0.0), "scorer.range_m"),
        (dict(camera_height=-1.0), "scorer.camera_height"),
        (dict(n_azimuth=30), "scorer.n_azimuth"),
        (dict(n_elevation=65), "scorer.n_elevation"),
        (dict(num_candidates=0), "scorer.num_candidates"),
        (dict(backend="cuda"), "scorer.backend"),
    ],
)
def test_validation_names_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        polo(**kwargs)


def test_runtime_input_errors():
    grid = room()
    s = polo(n_azimuth=8, n_elevation=2, range_m=1.0)
    with pytest.raises(ConfigError, match="agent.beta"):
        s.score(grid, np.array([[5, 5]]), np.zeros(1), beta=-1.0, lambda_=0.0)
    with pytest.raises(ValueError, match="inside"):
        s.sums(grid, np.array([[50, 5]]))
    with pytest.raises(ValueError, match="shape"):
        s.score(grid, np.array([[5, 5]]), np.zeros(2), beta=1.0, lambda_=0.0)
    with pytest.raises(ConfigError, match="scorer.reach"):
        max_prob(reach=-1)
