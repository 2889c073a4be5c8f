"""A small synthetic episode (house, ground truth, per-step percepts) for recorder tests, the
recording benchmark and the documentation picture, independent of the simulator and mapper.

Everything is deterministic from ``seed``. The sizes mimic the real loop: a 120x160 depth image, a
192x192 score map at 10 cm, and a voxel map whose occupied voxels (5 cm) are sampled on the
furniture and walls the robot has come close to.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from polo.types import (
    Action,
    AgentInfo,
    Detection,
    EpisodeSpec,
    EpisodeTruth,
    GridSpec2D,
    House,
    Instance,
    Kind,
    Observation,
    Percept,
    Pose,
    Room,
    Surface,
)


def synthetic_house(seed: int = 0) -> House:
    """Two rooms (8 m x 5 m in all) with walls, a table, a couch, a shelf, clutter and objects."""
    rooms = [Room(0, "kitchen", 0.0, 0.0, 4.0, 5.0), Room(1, "living_room", 4.0, 0.0, 8.0, 5.0)]
    inst: list[Instance] = []

    def add(cat, kind, room, mn, mx, support=-1, surfaces=()):
        inst.append(Instance(len(inst), cat, kind, room, mn, mx, support, surfaces))
        return len(inst) - 1

    for mn, mx in [((0, -0.1, 0), (8, 0, 2.5)), ((0, 5, 0), (8, 5.1, 2.5)),
                   ((-0.1, 0, 0), (0, 5, 2.5)), ((8, 0, 0), (8.1, 5, 2.5)),
                   ((3.95, 0, 0), (4.05, 2.0, 2.5)), ((3.95, 3.1, 0), (4.05, 5, 2.5))]:
        add("wall", Kind.WALL, -1, mn, mx)
    t = add("table", Kind.RECEPTACLE, 0, (1.0, 1.0, 0.0), (2.2, 1.8, 0.75),
            surfaces=(Surface(len(inst), 1.0, 1.0, 2.2, 1.8, 0.75),))
    add("counter", Kind.RECEPTACLE, 0, (0.0, 4.4, 0.0), (3.0, 5.0, 0.9),
        surfaces=(Surface(len(inst), 0.0, 4.4, 3.0, 5.0, 0.9),))
    add("couch", Kind.RECEPTACLE, 1, (5.0, 0.2, 0.0), (7.2, 1.1, 0.45),
        surfaces=(Surface(len(inst), 5.0, 0.2, 7.2, 1.1, 0.45),))
    s = add("table", Kind.RECEPTACLE, 1, (6.0, 3.2, 0.0), (7.2, 4.2, 0.75),
            surfaces=(Surface(len(inst), 6.0, 3.2, 7.2, 4.2, 0.75),))
    add("plant", Kind.CLUTTER, 1, (7.5, 4.5, 0.0), (7.9, 4.9, 1.0))
    add("cup", Kind.OBJECT, 1, (6.5, 3.6, 0.75), (6.58, 3.68, 0.85), support=s)
    add("book", Kind.OBJECT, 0, (1.4, 1.3, 0.75), (1.6, 1.45, 0.78), support=t)
    add("bowl", Kind.OBJECT, 0, (1.2, 4.6, 0.9), (1.35, 4.75, 0.96))
    obstacles = np.array([[i.aabb_min[0], i.aabb_min[1], i.aabb_max[0], i.aabb_max[1]]
                          for i in inst if i.kind != Kind.OBJECT])
    return House(seed=seed, rooms=rooms, doors=[], instances={i.instance_id: i for i in inst},
                 bounds=(0.0, 0.0, 8.0, 5.0), mjcf="<mujoco/>", obstacles=obstacles)


GOAL_CATEGORY = "cup"


def synthetic_truth(house: House, resolution: float = 0.05) -> EpisodeTruth:
    xmin, ymin, xmax, ymax = house.bounds
    grid = GridSpec2D(xmin, ymin, resolution, int(round((ymax - ymin) / resolution)),
                      int(round((xmax - xmin) / resolution)))
    iy, ix = np.mgrid[0 : grid.ny, 0 : grid.nx]
    x, y = grid.cell_to_world(iy, ix)
    goals = [i for i in house.instances.values() if i.category == GOAL_CATEGORY]
    centres = np.array([[(a + b) / 2 for a, b in zip(g.aabb_min, g.aabb_max, strict=True)]
                        for g in goals])
    dist = np.min(np.hypot(x[..., None] - centres[:, 0], y[..., None] - centres[:, 1]), axis=-1)
    navigable = np.ones(grid.shape, dtype=bool)
    for ob in house.obstacles:
        navigable &= ~((x >= ob[0] - 0.17) & (x <= ob[2] + 0.17)
                       & (y >= ob[1] - 0.17) & (y <= ob[3] + 0.17))
    recp = [i for i in house.instances.values() if i.category == "table"]
    return EpisodeTruth(
        grid=grid, navigable=navigable, floor=np.ones(grid.shape, dtype=bool),
        success_region=(dist <= 1.0) & navigable, geodesic=np.maximum(dist - 1.0, 0.0),
        goal_instance_ids=tuple(g.instance_id for g in goals), goal_positions=centres,
        promising_surfaces=tuple(s for r in recp for s in r.surfaces))


def synthetic_spec(house: House, episode_id: str = "synthetic_0") -> EpisodeSpec:
    goals = tuple(i.instance_id for i in house.instances.values()
                  if i.category == GOAL_CATEGORY)
    return EpisodeSpec(episode_id=episode_id, split="val", house_seed=house.seed,
                       goal_category=GOAL_CATEGORY, receptacle_category="table",
                       start=Pose(1.0, 3.0, 0.0), goal_instance_ids=goals, shortest_path=5.0)


@dataclass
class SyntheticMaps:
    """Stands in for the mapper's voxel map: ``occupied_voxels`` returns ``n_voxels`` world
    positions on furniture near the robot's path, with probabilities."""

    n_voxels: int
    rng: np.random.Generator
    voxel_size: float = 0.05

    def occupied_voxels(self, max_points: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_voxels if max_points is None else min(self.n_voxels, max_points)
        vs = self.voxel_size
        xyz = np.empty((n, 3), dtype=np.float32)
        xyz[:, 0] = np.floor(self.rng.uniform(0, 8, n) / vs) * vs + vs / 2
        xyz[:, 1] = np.floor(self.rng.uniform(0, 5, n) / vs) * vs + vs / 2
        xyz[:, 2] = np.floor(self.rng.uniform(0, 1.5, n) / vs) * vs + vs / 2
        p = self.rng.beta(0.5, 4.0, n).astype(np.float32)
        return xyz, p


def synthetic_actions(n_steps: int, seed: int = 0) -> list[Action]:
    """A plausible action sequence: mostly forward, runs of turns, STOP at the end."""
    rng = np.random.default_rng(seed)
    acts = []
    while len(acts) < n_steps - 1:
        acts += [Action.MOVE_FORWARD] * int(rng.integers(2, 6))
        acts += [Action(int(rng.integers(2, 4)))] * int(rng.integers(1, 4))
    return acts[: n_steps - 1] + [Action.STOP]


def synthetic_steps(
    house: House,
    n_steps: int = 100,
    *,
    seed: int = 0,
    height: int = 160,
    width: int = 120,
    n_voxels: int = 20_000,
    rgb: bool = False,
    score_every: int = 10,
) -> Iterator[tuple[int, Percept, Action, AgentInfo, dict[str, float]]]:
    """Yield ``(step, percept, action, info, metrics)`` like ``polo.episode.run_episode`` passes
    them to a recorder. Poses follow the actions inside the house (bouncing off its bounds)."""
    rng = np.random.default_rng(seed)
    maps = SyntheticMaps(n_voxels, rng)
    xmin, ymin, xmax, ymax = house.bounds
    pose = Pose(1.0, 3.0, 0.0)
    path_length = 0.0
    score_grid = GridSpec2D(pose.x - 9.6, pose.y - 9.6, 0.1, 192, 192)
    yy, xx = np.mgrid[0:192, 0:192].astype(np.float32)
    info = AgentInfo()
    for step, action in enumerate(synthetic_actions(n_steps, seed)):
        cols = np.linspace(1.5, 6.0, width, dtype=np.float32)[None, :]
        rows = np.linspace(0.6, 1.0, height, dtype=np.float32)[:, None]
        depth = (cols * rows + rng.normal(0, 0.01, (height, width))).astype(np.float32)
        depth[: height // 8] = np.inf
        ids = np.full((height, width), -1, dtype=np.int32)
        cy = rng.integers(height // 4, 3 * height // 4)
        cx = rng.integers(width // 4, 3 * width // 4)
        r = max(1, min(height, width) // 20)
        s_goal = np.zeros((height, width), np.float32)
        s_goal[cy - r : cy + r, cx - r : cx + r] = rng.uniform(0.3, 0.9)
        s_recp = np.zeros((height, width), np.float32)
        s_recp[height // 2 :, width // 4 : 3 * width // 4] = 0.6
        img = None
        if rgb:
            img = np.empty((height, width, 3), np.uint8)
            img[...] = (np.clip(depth[..., None], 0, 10) * 25).astype(np.uint8)
            img[..., 1] = (s_recp * 200).astype(np.uint8)
        obs = Observation(depth=depth, instance_ids=ids, pose=pose, step=step, rgb=img)
        percept = Percept(obs=obs, detection=Detection(s_goal, s_recp), maps=maps)
        if step % score_every == 0:
            gx, gy = rng.uniform(xmin + 0.5, xmax - 0.5), rng.uniform(ymin + 0.5, ymax - 0.5)
            wx = score_grid.origin_x + (xx + 0.5) * 0.1
            wy = score_grid.origin_y + (yy + 0.5) * 0.1
            score = np.exp(-((wx - gx) ** 2 + (wy - gy) ** 2) / 4.0).astype(np.float32)
            inside = (wx >= xmin) & (wx <= xmax) & (wy >= ymin) & (wy <= ymax)
            score[~inside] = np.nan
            path = np.linspace([pose.x, pose.y], [gx, gy], 12)
            info = AgentInfo(mode="explore", goal_xy=(gx, gy), path_xy=path, score_map=score,
                             score_grid=score_grid)
        metrics = {"explored_area": 0.2 * step, "checked_area": 0.05 * step,
                   "path_length": path_length}
        yield step, percept, action, info, metrics
        if action == Action.MOVE_FORWARD:
            nx, ny = pose.x + 0.25 * math.cos(pose.yaw), pose.y + 0.25 * math.sin(pose.yaw)
            if xmin + 0.3 < nx < xmax - 0.3 and ymin + 0.3 < ny < ymax - 0.3:
                path_length += 0.25
                pose = Pose(nx, ny, pose.yaw)
            else:
                pose = Pose(pose.x, pose.y, pose.yaw + math.pi / 2)
        elif action == Action.TURN_LEFT:
            pose = Pose(pose.x, pose.y, pose.yaw + math.radians(30))
        elif action == Action.TURN_RIGHT:
            pose = Pose(pose.x, pose.y, pose.yaw - math.radians(30))


def record_synthetic(recorder, n_steps: int = 35, n_voxels: int = 2000):
    """Record one synthetic episode of ``n_steps`` with ``recorder`` (a
    :class:`polo.types.Recorder`): returns (what ``end_episode`` returned, spec, steps)."""
    house = synthetic_house()
    truth, spec = synthetic_truth(house), synthetic_spec(house)
    recorder.start_episode(spec, house, truth)
    steps = list(synthetic_steps(house, n_steps, n_voxels=n_voxels, rgb=True))
    for s in steps:
        recorder.log_step(*s)
    result = {"episode_id": spec.episode_id, "success": 1.0, "spl": 0.4, "steps": n_steps,
              "path_length": steps[-1][4]["path_length"], "explored_curve": [0.0, 1.0]}
    return recorder.end_episode(result), spec, steps
