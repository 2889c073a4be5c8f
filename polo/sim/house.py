"""Procedural multi-room houses: ``generate_house(seed, params)`` builds a ``polo.types.House``.

One random generator, seeded by ``seed``, drives every step, so the same seed and parameters give
the same house:

1. the layout (:mod:`polo.sim.layout`): footprint, rooms, room types, doors, wall pieces;
2. a floor instance per room and the walls (``WALL_HEIGHT`` high);
3. furniture by room type (:mod:`polo.sim.furniture`), each receptacle topped with small objects
   as it is placed (:mod:`polo.sim.objects`), then clutter;
4. the MJCF and the obstacle footprints (:mod:`polo.sim.mjcf`).

:class:`HouseParams` holds the run parameters of generation, validated once when it is built. Its
fields have no defaults: each value comes from the ``sim`` node (``conf/sim/mujoco_house.yaml``),
the one owner of these values, and ``MujocoHouseSim`` builds its HouseParams once from its
arguments. The design tables (categories, sizes, priors, colours) belong to
:mod:`polo.sim.catalogue`.
"""

from __future__ import annotations

import numpy as np

from polo.sim.catalogue import CATEGORY_RGBA, WALL_HEIGHT, floor_rgba
from polo.sim.furniture import furnish
from polo.sim.layout import make_layout
from polo.sim.mjcf import HouseBuilder, box_geom
from polo.sim.params import HouseParams
from polo.types import House, Kind

__all__ = ["HouseParams", "generate_house"]


def generate_house(seed: int, params: HouseParams) -> House:
    """A seeded procedural house (see the module docstring). Same seed + params -> same house."""
    rng = np.random.default_rng([int(seed), 0x501])
    layout = make_layout(rng, seed, params)
    b = HouseBuilder()
    for r in layout.rooms:
        floor = box_geom(r.xmin, r.ymin, -0.02, r.xmax, r.ymax, 0.0, floor_rgba(r.room_type))
        b.add("floor", Kind.FLOOR, r.room_id, [floor])
    for x0, y0, x1, y1 in layout.walls:
        wall = box_geom(x0, y0, 0.0, x1, y1, WALL_HEIGHT, CATEGORY_RGBA["wall"])
        b.add("wall", Kind.WALL, -1, [wall])
    furnish(rng, b, layout, params)
    return b.finish(seed, layout.rooms, layout.doors, layout.bounds, params.robot_height)
