"""The compiled world: a house in MuJoCo, and the robot-disc collision rule.

* :func:`compile_house` compiles ``House.mjcf`` and maps every geom back to its instance (geom
  ``i{id}_g{k}``) and every small object to its body (``b{id}``).
* The robot is a disc on the floor plane that collides with ``House.obstacles`` (footprints of
  walls, furniture and clutter): :func:`disc_is_free` is the rule, motion (:func:`sweep_disc`)
  follows it, and :func:`polo.sim.truth.navigability` applies the same rule to grid cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from polo.types import House


@dataclass
class CompiledHouse:
    """A house compiled to MuJoCo with the geom -> instance lookup."""

    house: House
    model: mujoco.MjModel
    data: mujoco.MjData
    geom_instance: np.ndarray  # int32 [ngeom]: instance id per geom id
    instance_body: dict[int, int]  # small object instance -> its body id


def compile_house(house: House) -> CompiledHouse:
    """Compile ``house.mjcf`` and build the geom-id -> instance-id table from geom names."""
    model = mujoco.MjModel.from_xml_string(house.mjcf)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lut = np.full(model.ngeom, -1, dtype=np.int32)
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if name.startswith("i"):
            lut[g] = int(name[1:].split("_", 1)[0])
    bodies = {}
    for b in range(model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
        if name.startswith("b"):
            bodies[int(name[1:])] = b
    return CompiledHouse(house, model, data, lut, bodies)


def disc_clearance_sq(xy: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Squared distance from each point (K, 2) to each AABB footprint (N, 4): (K, N)."""
    x, y = xy[:, 0:1], xy[:, 1:2]
    dx = np.maximum(np.maximum(obstacles[None, :, 0] - x, 0.0), x - obstacles[None, :, 2])
    dy = np.maximum(np.maximum(obstacles[None, :, 1] - y, 0.0), y - obstacles[None, :, 3])
    return dx * dx + dy * dy


def disc_is_free(xy: np.ndarray, obstacles: np.ndarray, radius: float) -> np.ndarray:
    """The motion rule: a disc at each point (K, 2) is free iff it overlaps no footprint."""
    if len(obstacles) == 0:
        return np.ones(len(xy), dtype=bool)
    return np.all(disc_clearance_sq(xy, obstacles) >= radius * radius - 1e-12, axis=1)


def sweep_disc(
    x: float,
    y: float,
    dx: float,
    dy: float,
    obstacles: np.ndarray,
    radius: float,
    substep: float = 0.01,
) -> tuple[float, bool]:
    """Largest fraction t in [0, 1] the disc can move along (dx, dy) from (x, y), and whether
    it was stopped. Sub-steps of ``substep`` m, then bisection to ~0.1 mm at first contact."""
    length = math.hypot(dx, dy)
    if length == 0.0:
        return 0.0, False
    pad = radius + 1e-6
    lo_x, hi_x = min(x, x + dx) - pad, max(x, x + dx) + pad
    lo_y, hi_y = min(y, y + dy) - pad, max(y, y + dy) + pad
    near = obstacles[
        (obstacles[:, 0] < hi_x)
        & (obstacles[:, 2] > lo_x)
        & (obstacles[:, 1] < hi_y)
        & (obstacles[:, 3] > lo_y)
    ]
    if len(near) == 0:
        return 1.0, False
    n = max(2, int(math.ceil(length / substep)) + 1)
    ts = np.linspace(0.0, 1.0, n)
    pts = np.stack([x + ts * dx, y + ts * dy], axis=1)
    free = disc_is_free(pts, near, radius)
    if free.all():
        return 1.0, False
    k = int(np.argmin(free))
    if k == 0:
        return 0.0, True  # already touching and pushing in
    a, b = ts[k - 1], ts[k]
    for _ in range(14):
        m = 0.5 * (a + b)
        if disc_is_free(np.array([[x + m * dx, y + m * dy]]), near, radius)[0]:
            a = m
        else:
            b = m
    return float(a), True
