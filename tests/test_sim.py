"""Tests of sim=mujoco_house: house generation, sensing, motion, episodes, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from polo.errors import ConfigError, PoloError
from polo.geometry import depth_to_points, pixel_rays_world
from polo.sim.catalogue import OBJECT_CATEGORIES
from polo.sim.furniture import WALL_GAP
from polo.sim.house import HouseParams, generate_house
from polo.sim.mjcf import HouseBuilder, box_geom
from polo.sim.mujoco_sim import MujocoHouseSim
from polo.sim.truth import floor_mask, house_grid, navigability
from polo.sim.world import compile_house, disc_is_free
from polo.testing import camera, make_sim
from polo.types import Action, CameraSpec, EpisodeSpec, Kind, Pose, Room

SEEDS = list(range(30))


def _gl_available() -> bool:
    try:
        sim = make_sim(backend="egl")
        sim.reset(_box_room_episode(sim))
        return True
    except PoloError:
        return False


# ---------------------------------------------------------------------------------------------
# A hand-made scene: one 4 m x 4 m room, a 0.4 m box at x in [2, 2.4], y in [1.8, 2.2].


def _box_room(robot_height: float, seed: int = 999) -> tuple:
    b = HouseBuilder()
    rooms = [Room(0, "office", 0.0, 0.0, 4.0, 4.0)]
    b.add("floor", Kind.FLOOR, 0, [box_geom(0, 0, -0.02, 4, 4, 0)])
    t = 0.05
    for x0, y0, x1, y1 in (
        (-t, -t, 4 + t, t),
        (-t, 4 - t, 4 + t, 4 + t),
        (-t, -t, t, 4 + t),
        (4 - t, -t, 4 + t, 4 + t),
    ):
        b.add("wall", Kind.WALL, -1, [box_geom(x0, y0, 0, x1, y1, 2.5)])
    box = b.add("cabinet", Kind.RECEPTACLE, 0, [box_geom(2.0, 1.8, 0.0, 2.4, 2.2, 0.8)])
    return b.finish(seed, rooms, [], (0.0, 0.0, 4.0, 4.0), robot_height), box


def _box_room_episode(sim: MujocoHouseSim, pose: Pose = Pose(1.0, 2.0, 0.0)) -> EpisodeSpec:
    house, _ = _box_room(sim.house_params.robot_height)
    sim.register_house(house)
    return EpisodeSpec("hand", "custom", house.seed, "cup", "cabinet", pose, (), 0.0)


@pytest.fixture(scope="module")
def gl_ok() -> bool:
    return _gl_available()


@pytest.fixture(scope="module")
def test_sim() -> MujocoHouseSim:
    return make_sim(backend="raycast", raycast_threads=1)


@pytest.fixture(scope="module")
def params() -> HouseParams:
    """The house parameters of the composed config."""
    return make_sim().house_params


# ---------------------------------------------------------------------------------------------
# Houses


@pytest.mark.parametrize("seed", SEEDS)
def test_house_valid(seed: int, params: HouseParams) -> None:
    house = generate_house(seed, params)
    assert 5 <= len(house.rooms) <= 10
    xmin, ymin, xmax, ymax = house.bounds
    assert xmax - xmin <= 20.0 and ymax - ymin <= 20.0
    assert house.floor_area == pytest.approx((xmax - xmin) * (ymax - ymin))
    # doors connect all rooms
    adj = {r.room_id: set() for r in house.rooms}
    for d in house.doors:
        assert 0.9 - 1e-9 <= d.width <= 1.2 + 1e-9
        adj[d.rooms[0]].add(d.rooms[1])
        adj[d.rooms[1]].add(d.rooms[0])
    seen, todo = {0}, [0]
    while todo:
        for j in adj[todo.pop()] - seen:
            seen.add(j)
            todo.append(j)
    assert seen == set(adj)
    walls = [i for i in house.instances.values() if i.kind == Kind.WALL]
    assert all(w.aabb_max[2] == pytest.approx(2.5) for w in walls)
    recps = [i for i in house.instances.values() if i.kind == Kind.RECEPTACLE]
    assert len(recps) >= 15
    zones = []
    for d in house.doors:
        if d.axis == "y":
            zones.append((d.x - 1.0, d.y - d.width / 2, d.x + 1.0, d.y + d.width / 2))
        else:
            zones.append((d.x - d.width / 2, d.y - 1.0, d.x + d.width / 2, d.y + 1.0))
    for inst in house.instances.values():
        if inst.kind not in (Kind.RECEPTACLE, Kind.CLUTTER):
            continue
        lo, hi = inst.aabb_min, inst.aabb_max
        room = house.rooms[inst.room]
        # inside its room, clear of the wall faces by the wall gap
        assert lo[0] >= room.xmin + 0.05 + WALL_GAP - 1e-6 and hi[0] <= room.xmax - 0.1 + 1e-6
        assert lo[1] >= room.ymin + 0.05 + WALL_GAP - 1e-6 and hi[1] <= room.ymax - 0.1 + 1e-6
        for z in zones:  # clear of doorway approach zones
            assert not (lo[0] < z[2] and z[0] < hi[0] and lo[1] < z[3] and z[1] < hi[1])
        for s in inst.surfaces:
            assert 0.4 - 1e-6 <= s.z <= 1.4 + 1e-6
    objs = [i for i in house.instances.values() if i.kind == Kind.OBJECT]
    assert len(objs) >= 5
    for o in objs:
        size = max(np.subtract(o.aabb_max, o.aabb_min))
        assert 0.05 - 1e-9 <= size <= 0.2 + 1e-9
        sup = house.instances[o.support_id]
        assert sup.kind == Kind.RECEPTACLE
        on = [
            s
            for s in sup.surfaces
            if abs(o.aabb_min[2] - s.z) < 1e-6
            and s.xmin <= o.aabb_min[0]
            and o.aabb_max[0] <= s.xmax
            and s.ymin <= o.aabb_min[1]
            and o.aabb_max[1] <= s.ymax
        ]
        assert on, f"object {o.instance_id} does not rest on a surface of {sup.category}"


@pytest.mark.parametrize("seed", SEEDS[:10])
def test_rooms_navigably_connected(seed: int, params: HouseParams) -> None:
    from scipy import ndimage

    house = generate_house(seed, params)
    grid = house_grid(house, 0.05)
    nav = navigability(house.obstacles, grid, 0.17, floor_mask(house, grid))
    labels, n = ndimage.label(nav, structure=np.ones((3, 3)))
    main = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    for r in house.rooms:
        iy0, ix0 = grid.world_to_cell(r.xmin, r.ymin)
        iy1, ix1 = grid.world_to_cell(r.xmax, r.ymax)
        sub = labels[iy0:iy1, ix0:ix1]
        # the room's free floor is (almost all) one component with the rest of the house
        assert (sub == main).sum() >= 0.9 * (sub > 0).sum(), r.room_type


def test_same_seed_same_house(params: HouseParams) -> None:
    a, b = generate_house(123, params), generate_house(123, params)
    assert a.mjcf == b.mjcf and a.instances == b.instances
    assert generate_house(124, params).mjcf != a.mjcf


def test_generation_fast_enough(params: HouseParams) -> None:
    import dataclasses
    import time

    t = time.perf_counter()
    compile_house(generate_house(6, dataclasses.replace(params, min_rooms=10)))
    assert time.perf_counter() - t < 5.0  # generous; the benchmark reports the real figure


def test_geom_names_map_to_instances(test_sim: MujocoHouseSim) -> None:
    st = test_sim.load_house(3)
    lut = st.compiled.geom_instance
    assert (lut >= 0).all()
    assert set(lut.tolist()) == set(st.compiled.house.instances)


# ---------------------------------------------------------------------------------------------
# Sensing


@pytest.mark.parametrize("backend", ["raycast", "egl"])
def test_depth_analytic_box_room(backend: str, gl_ok: bool) -> None:
    if backend == "egl" and not gl_ok:
        pytest.skip("no OpenGL (set MUJOCO_GL=egl)")
    cam = camera(width=40, height=30, hfov_deg=60, tilt_deg=0.0, mount_height=0.5)
    sim = make_sim(backend=backend, camera=cam, raycast_threads=2)
    house, box = _box_room(sim.house_params.robot_height)
    obs = sim.reset(_box_room_episode(sim))
    ids, depth = obs.instance_ids, obs.depth
    wall_e = [
        i
        for i, inst in house.instances.items()
        if inst.kind == Kind.WALL and inst.aabb_min[0] > 3.9
    ][0]
    # box front face x=2.0 is planar depth 1.0, the east wall face x=3.95 is 2.95
    assert (ids == box).sum() > 20 and (ids == wall_e).sum() > 100
    np.testing.assert_allclose(depth[ids == box], 1.0, atol=2e-3)
    np.testing.assert_allclose(depth[ids == wall_e], 2.95, atol=3e-3)
    # centre column: the box occupies |y - 2| <= 0.2 at depth 1 -> pixels around the middle
    assert ids[cam.height // 2, cam.width // 2] == box
    # tilted camera: floor depth equals the analytic ray/plane intersection
    cam2 = camera(width=40, height=30, hfov_deg=60, tilt_deg=-40.0, mount_height=1.0)
    sim2 = make_sim(backend=backend, camera=cam2)
    pose = Pose(1.0, 1.0, math.radians(100))
    obs2 = sim2.reset(_box_room_episode(sim2, pose))
    origin, rays = pixel_rays_world(pose, cam2)
    floor_ids = [i for i, inst in house.instances.items() if inst.kind == Kind.FLOOR]
    m = np.isin(obs2.instance_ids, floor_ids)
    assert m.sum() > 200
    t = -origin[2] / rays[..., 2]
    np.testing.assert_allclose(obs2.depth[m], t[m], rtol=1e-3, atol=2e-3)
    # rows start at the top: the floor is nearer at the bottom row
    assert obs2.depth[-1].mean() < obs2.depth[0].mean()


def test_depth_range_limit() -> None:
    cam = camera(width=20, height=16, tilt_deg=0.0, max_depth=2.0)
    sim = make_sim(backend="raycast", camera=cam)
    obs = sim.reset(_box_room_episode(sim, Pose(0.5, 0.6, 0.0)))
    assert np.isinf(obs.depth).any() and np.isfinite(obs.depth).any()
    assert (obs.instance_ids[np.isinf(obs.depth)] == -1).all()
    assert obs.depth[np.isfinite(obs.depth)].max() <= 2.0
    assert obs.depth.dtype == np.float32 and obs.instance_ids.dtype == np.int32


def test_instance_ids_match_geometry(test_sim: MujocoHouseSim) -> None:
    ep = test_sim.episodes("test", count=2)[1]
    obs = test_sim.reset(ep)
    house = test_sim.house
    pts = depth_to_points(obs.depth, obs.pose, test_sim.camera)
    hit = obs.instance_ids >= 0
    assert hit.mean() > 0.9
    lo = np.array([house.instances[i].aabb_min for i in obs.instance_ids[hit]])
    hi = np.array([house.instances[i].aabb_max for i in obs.instance_ids[hit]])
    p = pts[hit]
    inside = np.all((p >= lo - 5e-3) & (p <= hi + 5e-3), axis=1)
    assert inside.mean() > 0.999


def test_backends_agree(gl_ok: bool) -> None:
    if not gl_ok:
        pytest.skip("no OpenGL (set MUJOCO_GL=egl)")
    sim = make_sim(backend="egl")
    eps = sim.episodes("test", count=3)
    for ep in eps:
        obs = sim.reset(ep)
        for _ in range(3):
            depth, ids, _ = sim.render(sim.pose, backend="raycast")
            assert (ids == obs.instance_ids).mean() > 0.995
            both = np.isfinite(depth) & np.isfinite(obs.depth)
            assert (np.isfinite(depth) == np.isfinite(obs.depth)).mean() > 0.995
            err = np.abs(depth[both] - obs.depth[both])
            assert np.median(err) < 1e-3 and (err < 0.01).mean() > 0.99
            obs = sim.step(Action.TURN_LEFT)


def test_rgb_render(gl_ok: bool) -> None:
    if not gl_ok:
        pytest.skip("no OpenGL (set MUJOCO_GL=egl)")
    sim = make_sim(backend="raycast", render_rgb=True)
    obs = sim.reset(sim.episodes("test", count=1)[0])
    assert obs.rgb is not None and obs.rgb.shape == (160, 120, 3) and obs.rgb.dtype == np.uint8
    assert obs.rgb.std() > 5


# ---------------------------------------------------------------------------------------------
# Motion


def test_collision_stops_at_contact() -> None:
    sim = make_sim(backend="raycast", camera=camera(width=8, height=6))
    sim.reset(_box_room_episode(sim, Pose(1.0, 2.0, 0.0)))
    obs = sim.step(Action.MOVE_FORWARD)
    assert not obs.collided and obs.pose.x == pytest.approx(1.25)
    for _ in range(3):
        obs = sim.step(Action.MOVE_FORWARD)
    assert obs.collided
    assert obs.pose.x == pytest.approx(2.0 - 0.17, abs=0.01) and obs.pose.x <= 2.0 - 0.17 + 1e-6
    assert obs.pose.y == pytest.approx(2.0)
    x = obs.pose.x
    obs = sim.step(Action.MOVE_FORWARD)
    assert obs.collided and obs.pose.x == pytest.approx(x, abs=1e-6)
    obs = sim.step(Action.TURN_LEFT)
    assert obs.pose.yaw == pytest.approx(math.radians(30))
    obs = sim.step(Action.TURN_RIGHT)
    obs = sim.step(Action.TURN_RIGHT)
    assert obs.pose.yaw == pytest.approx(-math.radians(30))
    obs = sim.step(Action.STOP)
    assert sim.done and obs.step == 9


def test_motion_matches_navigability() -> None:
    test_sim = make_sim(backend="raycast", camera=camera(width=8, height=6))
    ep = test_sim.episodes("test", count=1)[0]
    test_sim.reset(ep)
    truth = test_sim.truth
    obs_ = test_sim.house.obstacles
    rng = np.random.default_rng(0)
    iy, ix = np.nonzero(truth.floor)
    k = rng.choice(len(iy), 3000)
    x, y = truth.grid.cell_to_world(iy[k], ix[k])
    free = disc_is_free(np.stack([x, y], 1), obs_, test_sim.robot_radius)
    np.testing.assert_array_equal(free, truth.navigable[iy[k], ix[k]])
    # a random walk never ends inside an obstacle
    for a in rng.integers(1, 4, 200):
        o = test_sim.step(Action(int(a)))
        assert disc_is_free(np.array([[o.pose.x, o.pose.y]]), obs_, test_sim.robot_radius)[0]


# ---------------------------------------------------------------------------------------------
# Episodes


def test_episodes_solvable(test_sim: MujocoHouseSim) -> None:
    eps = test_sim.episodes("test", count=24)
    assert len({e.episode_id for e in eps}) == 24
    assert len({e.house_seed for e in eps}) == 12
    for ep in eps:
        assert ep.episode_id.startswith(f"test_h{ep.house_seed}_e")
        test_sim.reset(ep)
        t = test_sim.truth
        iy, ix = t.grid.world_to_cell(ep.start.x, ep.start.y)
        assert t.navigable[iy, ix]
        assert np.isfinite(ep.shortest_path) and ep.shortest_path >= 3.0
        assert t.geodesic[iy, ix] == pytest.approx(ep.shortest_path)
        assert t.success_region.any() and not (t.success_region & ~t.navigable).any()
        assert (t.geodesic[t.success_region] == 0).all()
        assert len(t.goal_positions) == len(ep.goal_instance_ids) > 0
        for g in ep.goal_instance_ids:
            inst = test_sim.house.instances[g]
            assert inst.category == ep.goal_category
            assert test_sim.house.instances[inst.support_id].category == ep.receptacle_category
        assert t.promising_surfaces
        assert all(
            test_sim.house.instances[s.instance_id].category == ep.receptacle_category
            for s in t.promising_surfaces
        )
        ry, rx = np.nonzero(t.success_region)
        sx, sy = t.grid.cell_to_world(ry, rx)
        dmin = np.min(
            np.hypot(
                sx[:, None] - t.goal_positions[None, :, 0],
                sy[:, None] - t.goal_positions[None, :, 1],
            ),
            axis=1,
        )
        assert dmin.max() <= 1.0 + 1e-9


def test_splits_disjoint_and_deterministic() -> None:
    a = make_sim(backend="raycast")
    b = make_sim(backend="raycast")
    test = a.episodes("test", count=12)
    assert test == b.episodes("test", count=12)
    assert a.episodes("test", count=5) == test[:5]
    val = a.episodes("val", count=3)
    train = a.episodes("train", count=3)
    seeds = [{e.house_seed for e in s} for s in (test, val, train)]
    assert not (seeds[0] & seeds[1]) and not (seeds[0] & seeds[2]) and not (seeds[1] & seeds[2])
    # same episode + same actions -> same observations
    oa, ob = a.reset(test[3]), b.reset(test[3])
    for act in [1, 1, 2, 1, 3, 1, 1]:
        oa, ob = a.step(Action(act)), b.step(Action(act))
    assert oa.pose == ob.pose
    np.testing.assert_array_equal(oa.depth, ob.depth)
    np.testing.assert_array_equal(oa.instance_ids, ob.instance_ids)


def test_goal_categories_filter() -> None:
    sim = make_sim(backend="raycast", goal_categories=["book", "cup"])
    assert {e.goal_category for e in sim.episodes("test", count=12)} <= {"book", "cup"}


def test_unsolvable_house_raises() -> None:
    sim = make_sim(backend="raycast")
    house, _ = _box_room(sim.house_params.robot_height, seed=4242)  # no small objects at all
    sim.register_house(house)
    with pytest.raises(PoloError, match="sim.seed=4242"):
        sim.house_episodes(4242)


# ---------------------------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        (dict(forward_step=-0.25), "sim.forward_step"),
        (dict(max_steps=0), "sim.max_steps"),
        (dict(goal_categories=["cup", "unicorn"]), "sim.goal_categories"),
        (dict(backend="vulkan"), "sim.backend"),
        (dict(robot_radius=0.0), "sim.robot_radius"),
        (dict(turn_deg=0.0), "sim.turn_deg"),
        (dict(success_distance=-1.0), "sim.success_distance"),
        (dict(nav_resolution=5.0), "sim.nav_resolution"),
        (dict(min_rooms=2), "sim.min_rooms"),
        (dict(max_rooms=12), "sim.max_rooms"),
        (dict(door_width=[1.2, 0.9]), "sim.door_width"),
        (dict(room_area=[14.0]), "sim.room_area"),
        (dict(min_receptacles=1.5), "sim.min_receptacles"),
        (dict(start_clearance=0.1), "sim.start_clearance"),
        (dict(house_cache_size=0), "sim.house_cache_size"),
        (dict(seed=-3), "sim.seed"),
        (dict(camera={"width": 0}), "sim.camera.width"),
        (dict(camera={"widht": 10}), "sim.camera"),
    ],
)
def test_validation_names_key(kwargs: dict, key: str) -> None:
    if "camera" in kwargs:  # a camera given as a mapping: the config's camera with one key changed
        from polo.testing import config_node

        cam = {k: v for k, v in config_node("sim.camera").items() if k != "_target_"}
        kwargs = {"camera": {**cam, **kwargs["camera"]}}
    with pytest.raises(ConfigError) as err:
        make_sim(**kwargs)
    assert key in str(err.value) and "\n" not in str(err.value)


def test_the_yaml_is_the_one_source_of_sim_values() -> None:
    """Each key of conf/sim/mujoco_house.yaml is a required keyword of the simulator, and the house
    parameters restate none of them as defaults."""
    import dataclasses
    import inspect

    from omegaconf import OmegaConf

    from polo.testing import CONF_DIR

    keys = set(OmegaConf.load(CONF_DIR / "sim" / "mujoco_house.yaml")) - {"_target_"}
    args = inspect.signature(MujocoHouseSim).parameters
    assert set(args) == keys
    assert all(a.kind is a.KEYWORD_ONLY and a.default is a.empty for a in args.values())
    fields = dataclasses.fields(HouseParams)
    assert {f.name for f in fields} <= keys
    missing = dataclasses.MISSING
    assert all(f.default is missing and f.default_factory is missing for f in fields)


def test_all_goal_categories_known() -> None:
    sim = make_sim(backend="raycast", goal_categories=list(OBJECT_CATEGORIES))
    assert sim.dataset.goal_categories == OBJECT_CATEGORIES


def test_hydra_config_and_house_runner(tmp_path) -> None:
    import os

    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from runners.house import HouseRunner

    conf = os.path.join(os.path.dirname(__file__), "..", "conf", "sim")
    with initialize_config_dir(config_dir=os.path.abspath(conf), version_base=None):
        # alone, without the root config: the protocol value it interpolates given here
        cfg = compose(config_name="mujoco_house",
                      overrides=["backend=raycast", "success_cells=navigable"])
    sim = instantiate(cfg)
    assert isinstance(sim, MujocoHouseSim) and isinstance(sim.camera, CameraSpec)
    assert (sim.camera.width, sim.camera.height) == (120, 160)
    out = HouseRunner(sim=sim, output_dir=str(tmp_path), seed=cfg.seed).run()
    assert os.path.getsize(out["png"]) > 10_000
    import mujoco

    mujoco.MjModel.from_xml_path(out["xml"])


def test_success_cells_any_counts_a_stop_in_reach_and_in_view_at_the_edge_of_the_free_space():
    """val_h20005_e001 (POLo-R, gt, protocol v6) stopped 0.71 m from the book, in clear view, in
    a 5 cm cell whose centre the robot's disc could not take: a failure under
    ``success_cells=navigable``, a success under ``any``; the episodes and paths stay the same."""
    from polo.metrics.episode import is_success

    stop = Pose(1.0057238284792425, 5.212963787483197, 1.2180142131061338)
    truths = {}
    for cells in ("navigable", "any"):
        sim = make_sim([f"sim.success_cells={cells}"])
        ep = sim.episodes("val", 52)[51]
        assert ep.episode_id == "val_h20005_e001"
        sim.reset(ep)
        truths[cells] = sim.truth
        assert sim.in_success_region(stop) is (cells == "any")
        assert is_success(sim.truth, stop, True) is (cells == "any")
    old, new = truths["navigable"], truths["any"]
    assert old.stop_region is None and np.array_equal(old.success_region, new.success_region)
    assert np.array_equal(old.geodesic, new.geodesic)
    assert (new.stop_region >= new.success_region).all()  # a superset, of cells in reach only
    ry, rx = np.nonzero(new.stop_region)
    sx, sy = new.grid.cell_to_world(ry, rx)
    d = np.hypot(sx[:, None] - new.goal_positions[None, :, 0],
                 sy[:, None] - new.goal_positions[None, :, 1]).min(axis=1)
    assert d.max() <= 1.0 + 1e-9
    with pytest.raises(ConfigError, match="sim.success_cells"):
        make_sim(["sim.success_cells=everywhere"])
