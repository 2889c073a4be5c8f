"""The run parameters of house generation (:class:`HouseParams`), validated once when built; the
generator (:mod:`polo.sim.house`) and its steps (:mod:`polo.sim.layout`,
:mod:`polo.sim.furniture`) read them."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from polo.errors import ConfigError, check_int, check_range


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
