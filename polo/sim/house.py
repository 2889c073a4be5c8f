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

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from polo.errors import ConfigError, check_int, check_range
from polo.sim.catalogue import CATEGORY_RGBA, WALL_HEIGHT, floor_rgba
from polo.sim.furniture import furnish
from polo.sim.layout import make_layout
from polo.sim.mjcf import HouseBuilder, box_geom
from polo.types import House, Kind


@dataclass(frozen=True)
class HouseParams:
    """House-generation parameters (the ``sim.<field>`` keys); out-of-range values raise a
    ConfigError naming the key.

    ``room_area`` and ``door_width`` are [min, max] ranges (m^2, m); ``robot_height`` sets which
    instances are obstacles (those between 0.1 m and this height).
    """

    min_rooms: int
    max_rooms: int
    room_area: tuple[float, float]
    max_size: float
    min_room_dim: float
    door_width: tuple[float, float]
    extra_door_prob: float
    clutter: bool
    max_objects_per_receptacle: int
    min_receptacles: int
    robot_height: float

    def __post_init__(self) -> None:
        def put(name: str, value: object) -> None:  # normalised once, here (frozen)
            object.__setattr__(self, name, value)

        put("room_area", _pair("sim.room_area", self.room_area))
        put("door_width", _pair("sim.door_width", self.door_width))
        put("min_rooms", check_int("sim.min_rooms", self.min_rooms, 3, 10))
        put("max_rooms", check_int("sim.max_rooms", self.max_rooms, self.min_rooms, 10))
        check_range("sim.room_area[0]", self.room_area[0], 6.0)
        check_range("sim.room_area[1]", self.room_area[1], self.room_area[0])
        check_range("sim.max_size", self.max_size, 6.0, 60.0)
        check_range("sim.min_room_dim", self.min_room_dim, 2.0, 6.0)
        check_range("sim.door_width[0]", self.door_width[0], 0.6, 2.0)
        check_range("sim.door_width[1]", self.door_width[1], self.door_width[0], 2.0)
        check_range("sim.extra_door_prob", self.extra_door_prob, 0.0, 1.0)
        put("max_objects_per_receptacle",
            check_int("sim.max_objects_per_receptacle", self.max_objects_per_receptacle, 0, 100))
        put("min_receptacles", check_int("sim.min_receptacles", self.min_receptacles, 0, 200))
        check_range("sim.robot_height", self.robot_height, 0.1, 3.0, lo_open=True)
        for name in ("max_size", "min_room_dim", "extra_door_prob", "robot_height"):
            put(name, float(getattr(self, name)))
        put("clutter", bool(self.clutter))
        if self.min_rooms * self.room_area[0] > self.max_size**2:
            raise ConfigError(
                "sim.max_size", f"{self.max_size} m is too small for {self.min_rooms} rooms"
            )


def _pair(key: str, value: Iterable[float]) -> tuple[float, float]:
    """``value`` as a (min, max) pair of floats; ConfigError naming ``key`` otherwise."""
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        pair = ()
    if len(pair) != 2:
        raise ConfigError(key, f"expected a [min, max] pair, got {value!r}")
    return pair[0], pair[1]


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
