"""Planner and path follower."""

import math

import numpy as np
import pytest

from polo.planning.follower import choose_action
from polo.testing import make
from polo.types import Action, GridSpec2D, Pose


def _room(n=120, res=0.05):
    """A 6 m room with a dividing wall and one gap; all known."""
    nav = np.ones((n, n), bool)
    nav[:2, :] = nav[-2:, :] = nav[:, :2] = nav[:, -2:] = False
    nav[:, 60:62] = False
    nav[50:70, 60:62] = True  # a 1 m doorway
    return nav, GridSpec2D(0.0, 0.0, res, n, n)


def test_distance_field_goes_through_the_door():
    nav, g = _room()
    pl = make("planner")
    pose = Pose(1.0, 1.0, 0.0)
    pmap = pl.planning_map(nav, g, np.ones_like(nav), pose)
    src = pl.sources_near(pmap, np.array([[5.0, 1.0]]), 0.1)
    d = pl.distance_field(pmap, src)
    iy, ix = pmap.grid.world_to_cell(1.0, 1.0)
    # straight line is 4 m; through the door at y ~ 3 m it is longer
    via_door = math.hypot(2.0, 2.0) * 2
    assert d[iy, ix] > 4.5
    assert abs(d[iy, ix] - via_door) < 0.6


def test_planner_never_targets_unreachable_cells():
    nav, g = _room()
    nav[50:70, 60:62] = False  # close the door
    pl = make("planner")
    pose = Pose(1.0, 1.0, 0.0)
    pmap = pl.planning_map(nav, g, np.ones_like(nav), pose)
    src = pl.sources_near(pmap, np.array([[5.0, 1.0]]), 0.1)
    d = pl.distance_field(pmap, src)
    iy, ix = pmap.grid.world_to_cell(1.0, 1.0)
    assert np.isinf(d[iy, ix])
    # inflated walls are never free
    wall_y, wall_x = pmap.grid.world_to_cell(3.0, 3.05)
    assert not pmap.free[wall_y, wall_x]


def test_follower_reaches_goal_without_collisions():
    nav, g = _room()
    pl = make("planner")
    pose = Pose(1.0, 1.0, 0.0)
    goal = np.array([[5.0, 1.0]])
    pmap = pl.planning_map(nav, g, np.ones_like(nav), pose)
    d = pl.distance_field(pmap, pl.sources_near(pmap, goal, 0.3))
    for _ in range(400):
        a, _ = choose_action(d, pmap.grid, pose)
        if a == Action.STOP:
            break
        if a == Action.MOVE_FORWARD:
            pose = Pose(pose.x + 0.25 * math.cos(pose.yaw), pose.y + 0.25 * math.sin(pose.yaw),
                        pose.yaw)
            iy, ix = g.world_to_cell(pose.x, pose.y)
            assert nav[iy, ix]
        else:
            dy = math.radians(30) * (1 if a == Action.TURN_LEFT else -1)
            pose = Pose(pose.x, pose.y, pose.yaw + dy)
    assert math.hypot(pose.x - 5.0, pose.y - 1.0) < 0.45


def test_descend_path_ends_at_goal():
    from polo.planning.planner import descend_path

    nav, g = _room()
    pl = make("planner")
    pose = Pose(1.0, 1.0, 0.0)
    pmap = pl.planning_map(nav, g, np.ones_like(nav), pose)
    d = pl.distance_field(pmap, pl.sources_near(pmap, np.array([[5.0, 1.0]]), 0.2))
    path = descend_path(d, pmap.grid, 1.0, 1.0)
    assert len(path) > 20
    assert np.hypot(*(path[-1] - [5.0, 1.0])) < 0.3
    # every waypoint is traversable
    iy, ix = pmap.grid.world_to_cell(path[:, 0], path[:, 1])
    assert pmap.free[iy, ix].all()


def _boxed_field(corridor_deg):
    """Robot at (1, 1) pressed into an inflation margin: finite field only on a 0.15 m disc
    around it and along one narrow corridor that ends before a full forward step."""
    g = GridSpec2D(origin_x=0.0, origin_y=0.0, resolution=0.02, ny=100, nx=100)
    iy, ix = np.mgrid[:100, :100]
    x, y = g.cell_to_world(iy, ix)
    dx, dy = x - 1.0, y - 1.0
    r = np.hypot(dx, dy)
    a = np.radians(corridor_deg)
    along = dx * np.cos(a) + dy * np.sin(a)
    across = np.abs(-dx * np.sin(a) + dy * np.cos(a))
    ok = (r <= 0.15) | ((along > 0) & (along < 0.2) & (across < 0.03))
    return np.where(ok, 1.0 - 0.1 * np.clip(along, 0, None), np.inf), g


@pytest.mark.parametrize("deg, expected", [(0, Action.MOVE_FORWARD), (-60, Action.TURN_RIGHT),
                                           (90, Action.TURN_LEFT)])
def test_boxed_in_robot_heads_for_the_way_out(deg, expected):
    field, g = _boxed_field(deg)
    action, _ = choose_action(field, g, Pose(1.0, 1.0, 0.0))
    assert action == expected


def test_boxed_in_robot_skips_bump_blocked_headings():
    field, g = _boxed_field(0)
    action, _ = choose_action(field, g, Pose(1.0, 1.0, 0.0), blocked={0})
    assert action != Action.MOVE_FORWARD


def _corridor(width: float, res: float = 0.05):
    """Two rooms joined by a 2 m corridor ``width`` wide (wall to wall) along y = 2 m."""
    nav = np.zeros((80, 120), bool)
    nav[5:75, 2:40] = True  # room A, x 0.1-2.0 m
    nav[5:75, 80:118] = True  # room B, x 4.0-5.9 m
    c, w = int(round(2.0 / res)), int(round(width / res))
    nav[c - w // 2: c - w // 2 + w, 40:80] = True
    return nav, GridSpec2D(0.0, 0.0, res, 80, 120)


def _drive(nav, g, planner, pose, goal_xy, steps=300, radius=0.17):
    """Follow the planner's field with a disc robot that stops short of any wall it would touch
    (as the simulator does); the final pose."""
    from scipy import ndimage

    clear = ndimage.distance_transform_edt(nav) * g.resolution
    pmap = planner.planning_map(nav, g, np.ones_like(nav), pose)
    d = planner.distance_field(pmap, planner.sources_near(pmap, np.array([goal_xy]), 0.3))
    for _ in range(steps):
        fine = None if pmap.fine_free is None else (pmap.fine_free, pmap.fine_grid)
        a, _ = choose_action(d, pmap.grid, pose, clearance=fine)
        if a == Action.STOP:
            break
        if a == Action.MOVE_FORWARD:
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            iy, ix = g.world_to_cell(pose.x + np.linspace(0.05, 0.25, 5) * c,
                                     pose.y + np.linspace(0.05, 0.25, 5) * s)
            if (clear[iy, ix] >= radius).all():
                pose = Pose(pose.x + 0.25 * c, pose.y + 0.25 * s, pose.yaw)
        else:
            turn = math.radians(30) * (1 if a == Action.TURN_LEFT else -1)
            pose = Pose(pose.x, pose.y, pose.yaw + turn)
    return pose


@pytest.mark.parametrize("yaw_deg", [-7, 7, 15])
def test_a_narrow_passage_is_followed_at_the_maps_resolution(yaw_deg):
    """A 0.55 m corridor (a robot-centre band of 0.21 m): pooled to 10 cm cells and inflated, the
    planner keeps one free cell across it, plans through it, and the follower, whose headings are
    the start yaw plus multiples of 30 degrees, finds no step that stays on that cell and stops
    in front of it (protocol v1/v2). Planning at the map's 5 cm (protocol v3) it gets through;
    so it does planning on 10 cm cells pooled from the 5 cm clearance, its steps checked on the
    robot's disc at 5 cm (``fine_clearance``, protocol v6: a quarter of the FMM cells)."""
    nav, g = _corridor(0.55)
    start = Pose(1.2, 2.0, math.radians(yaw_deg))
    coarse = _drive(nav, g, make("planner", resolution=0.1, fine_clearance=False), start,
                    (5.0, 2.0))
    fine = _drive(nav, g, make("planner", resolution=0.05, fine_clearance=False), start,
                  (5.0, 2.0))
    pooled = _drive(nav, g, make("planner", resolution=0.1, fine_clearance=True), start,
                    (5.0, 2.0))
    assert coarse.x < 2.5  # the trap: stuck at the corridor's mouth (x = 2 m)
    assert fine.x > 4.5 and pooled.x > 4.5  # through, in room B


def test_fine_clearance_pools_the_fine_free_cells_and_checks_steps_on_them():
    nav, g = _room()
    pose = Pose(1.0, 1.0, 0.0)
    pm = make("planner", resolution=0.1, fine_clearance=True).planning_map(
        nav, g, np.ones_like(nav), pose)
    assert pm.fine_grid.resolution == 0.05 and pm.fine_free.shape == (2 * pm.free.shape[0],
                                                                      2 * pm.free.shape[1])
    # planned on: 10 cm cells with a 5 cm cell clear of the walls by the disc + margin
    fine = make("planner", resolution=0.05).planning_map(nav, g, np.ones_like(nav), pose).free
    ny, nx = pm.free.shape
    assert (pm.free == fine.reshape(ny, 2, nx, 2).any(axis=(1, 3))).all()
    # stepped on: the 5 cm cells where the robot's disc clears the walls (no margin)
    disc = make("planner", resolution=0.05, inflation_margin=0.0).planning_map(
        nav, g, np.ones_like(nav), pose).free
    assert (pm.fine_free == disc).all() and disc.sum() > fine.sum()
    # a step whose end leaves the clearance is not usable, even where the coarse field is finite
    field = np.zeros(pm.free.shape)
    blocked_ahead = pm.fine_free.copy()
    iy, ix = pm.fine_grid.world_to_cell(1.2, 1.0)
    blocked_ahead[iy - 1: iy + 2, ix - 1: ix + 2] = False
    a, v = choose_action(field, pm.grid, pose, clearance=(blocked_ahead, pm.fine_grid))
    assert a != Action.MOVE_FORWARD or not math.isfinite(v)


@pytest.mark.parametrize("fine_clearance", [False, True])
def test_tight_speed_keeps_a_passage_narrower_than_the_margin_at_a_cost(fine_clearance):
    """A 0.40 m corridor clears the robot's 0.17 m disc but not disc + 3 cm margin: with the hard
    margin (``tight_speed`` null) room B is cut off; with ``tight_speed`` its cells are free at
    that speed, so B is reachable and the 2 m corridor costs 1 / speed per metre. In the open
    1 m doorway room the fields agree: paths keep the margin where it costs nothing."""
    nav, g = _corridor(0.40)
    start, goal = Pose(1.2, 2.0, 0.0), np.array([[5.0, 2.0]])

    def cost(speed, nav=nav, start=start, goal=goal):
        pl = make("planner", resolution=0.1, fine_clearance=fine_clearance, tight_speed=speed)
        pm = pl.planning_map(nav, g, np.ones_like(nav), start)
        d = pl.distance_field(pm, pl.sources_near(pm, goal, 0.3))
        return float(d[pm.grid.world_to_cell(start.x, start.y)])

    assert math.isinf(cost(None))
    fast, slow = cost(1.0), cost(0.25)
    assert 3.0 < fast < 4.5  # straight along the corridor: 3.8 m less the goal's 0.3 m
    assert slow > fast + 2.0 / 0.25 - 2.0 - 0.5  # the corridor's 2 m at a quarter of the speed
    nav, g = _room()
    door = [cost(s, nav=nav, start=Pose(1.0, 1.0, 0.0)) for s in (None, 0.25)]
    assert abs(door[0] - door[1]) < 0.05


def test_tight_speed_out_of_range_is_one_line():
    from polo.errors import ConfigError

    with pytest.raises(ConfigError, match="tight_speed"):
        make("planner", tight_speed=0.0)
