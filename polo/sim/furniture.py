"""Furniture: receptacles by room recipe, then clutter (plants, boxes, lamps, bins).

Receptacles stand against a wall (``WALL_GAP`` from its face) or free, at least ``CLEARANCE`` from
each other and from walls they do not stand against, and never in a door's approach zone, so the
robot can walk around everything; clutter follows the same rules. Each receptacle is built from
boxes / cylinders in its own frame (``u`` along its back wall, ``v`` away from it) and exposes its
top surfaces (table tops, shelf levels, seats), which receive small objects
(:mod:`polo.sim.objects`) as soon as it is placed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from polo.sim.catalogue import (
    CATEGORY_RGBA,
    CLUTTER_SPECS,
    RECEPTACLE_SPECS,
    ROOM_CLUTTER,
    ROOM_RECIPES,
    WALL_THICKNESS,
)
from polo.sim.layout import Layout, Rect
from polo.sim.mjcf import Geom, HouseBuilder, box_geom
from polo.sim.objects import place_objects
from polo.types import Door, Kind, Room, Surface

if TYPE_CHECKING:
    from polo.sim.params import HouseParams

WALL_GAP = 0.05  # furniture backs stand this far from a wall face
CLEARANCE = 0.55  # free gap between footprints (robot diameter 0.34 m + margin)
DOOR_ZONE_DEPTH = 1.0  # door approach zone depth into each room
DOOR_ZONE_SIDE = 0.25  # door approach zone extra width on each side of the gap


def furnish(
    rng: np.random.Generator, b: HouseBuilder, layout: Layout, params: HouseParams
) -> None:
    """Receptacles from each room's recipe (topped up to ``params.min_receptacles`` from the
    recipes of area-weighted random rooms), then clutter when ``params.clutter``."""
    rooms = layout.rooms
    spaces = [_room_space(r, layout.doors) for r in rooms]

    def add_receptacle(r: Room, cat: str) -> bool:
        return _add_receptacle(
            rng, b, spaces[r.room_id], r, cat, params.max_objects_per_receptacle
        )

    n_recp = 0
    for r in rooms:
        for cat, lo, hi in ROOM_RECIPES[r.room_type]:
            for _ in range(int(rng.integers(lo, hi + 1))):
                n_recp += add_receptacle(r, cat)
    areas = np.array([r.area for r in rooms])
    for _ in range(60):
        if n_recp >= params.min_receptacles:
            break
        r = rooms[int(rng.choice(len(rooms), p=areas / areas.sum()))]
        recipe = ROOM_RECIPES[r.room_type]
        n_recp += add_receptacle(r, recipe[int(rng.integers(len(recipe)))][0])
    if params.clutter:
        for r in rooms:
            for cat, lo, hi in ROOM_CLUTTER[r.room_type]:
                for _ in range(int(rng.integers(lo, hi + 1))):
                    _add_clutter(rng, b, spaces[r.room_id], r, cat)


def _room_space(r: Room, doors: list[Door]) -> _RoomSpace:
    """The free space of room ``r``: inside its wall faces, minus its doors' approach zones."""
    zones = []
    for d in doors:
        if r.room_id not in d.rooms:
            continue
        if d.axis == "y":
            zones.append(
                (
                    d.x - DOOR_ZONE_DEPTH,
                    d.y - d.width / 2 - DOOR_ZONE_SIDE,
                    d.x + DOOR_ZONE_DEPTH,
                    d.y + d.width / 2 + DOOR_ZONE_SIDE,
                )
            )
        else:
            zones.append(
                (
                    d.x - d.width / 2 - DOOR_ZONE_SIDE,
                    d.y - DOOR_ZONE_DEPTH,
                    d.x + d.width / 2 + DOOR_ZONE_SIDE,
                    d.y + DOOR_ZONE_DEPTH,
                )
            )
    t = WALL_THICKNESS / 2
    return _RoomSpace((r.xmin + t, r.ymin + t, r.xmax - t, r.ymax - t), zones, [])


def _add_receptacle(
    rng: np.random.Generator,
    b: HouseBuilder,
    space: _RoomSpace,
    r: Room,
    cat: str,
    max_objects: int,
) -> bool:
    """Place one receptacle of category ``cat`` in room ``r`` with its small objects; False when
    no spot fits."""
    spec = RECEPTACLE_SPECS[cat]
    w, d, h = (rng.uniform(*spec["w"]), rng.uniform(*spec["d"]), rng.uniform(*spec["h"]))
    if cat == "stool":
        d = w
    place = spec["place"]
    if cat == "couch" and r.room_type == "living_room":
        place = "any"
    spot = space.claim(rng, w, d, place)
    if spot is None:
        return False
    facing, x0, y0 = spot
    rgba = CATEGORY_RGBA[cat]
    jitter = rng.uniform(0.85, 1.1)
    f = _Frame(facing, x0, y0, w, d, tuple(min(1.0, c * jitter) for c in rgba[:3]) + (1.0,))
    _build_receptacle(rng, cat, f, h)
    rid = b.add(cat, Kind.RECEPTACLE, r.room_id, f.geoms, surfaces=tuple(f.surfaces))
    place_objects(rng, b, rid, r.room_id, r.room_type, max_objects)
    return True


def _add_clutter(
    rng: np.random.Generator, b: HouseBuilder, space: _RoomSpace, r: Room, cat: str
) -> None:
    """Place one clutter item of category ``cat`` against a wall of room ``r``, if one fits."""
    spec = CLUTTER_SPECS[cat]
    w, h = rng.uniform(*spec["w"]), rng.uniform(*spec["h"])
    d = w if cat != "box" else rng.uniform(*spec["w"])
    spot = space.claim(rng, w, d, "wall")
    if spot is None:
        return
    facing, x0, y0 = spot
    f = _Frame(facing, x0, y0, w, d, CATEGORY_RGBA[cat])
    _build_clutter(rng, cat, f, h)
    b.add(cat, Kind.CLUTTER, r.room_id, f.geoms)


def _to_world(facing: int, x0: float, y0: float, w: float, d: float, u: float, v: float):
    """Local (u along the back wall, v away from it) -> world (x, y) for a footprint at (x0, y0).

    facing: 0 front +y, 1 front -y, 2 front +x, 3 front -x."""
    if facing == 0:
        return x0 + u, y0 + v
    if facing == 1:
        return x0 + w - u, y0 + d - v
    if facing == 2:
        return x0 + v, y0 + w - u
    return x0 + d - v, y0 + u


def _footprint_dims(facing: int, w: float, d: float) -> tuple[float, float]:
    return (w, d) if facing < 2 else (d, w)


class _Frame:
    """Maps parts given in an item's local frame to world geoms and surfaces."""

    def __init__(self, facing, x0, y0, w, d, rgba):
        self.facing, self.x0, self.y0, self.w, self.d, self.rgba = facing, x0, y0, w, d, rgba
        self.geoms: list[Geom] = []
        self.surfaces: list[Surface] = []

    def _rect(self, u0, v0, u1, v1):
        xa, ya = _to_world(self.facing, self.x0, self.y0, self.w, self.d, u0, v0)
        xb, yb = _to_world(self.facing, self.x0, self.y0, self.w, self.d, u1, v1)
        return min(xa, xb), min(ya, yb), max(xa, xb), max(ya, yb)

    def box(self, u0, v0, z0, u1, v1, z1, rgba=None):
        x0, y0, x1, y1 = self._rect(u0, v0, u1, v1)
        self.geoms.append(box_geom(x0, y0, z0, x1, y1, z1, rgba or self.rgba))

    def cylinder(self, uc, vc, z0, z1, r, rgba=None):
        x, y = _to_world(self.facing, self.x0, self.y0, self.w, self.d, uc, vc)
        self.geoms.append(
            Geom("cylinder", (x, y, (z0 + z1) / 2), (r, (z1 - z0) / 2), rgba or self.rgba)
        )

    def sphere(self, uc, vc, zc, r, rgba=None):
        x, y = _to_world(self.facing, self.x0, self.y0, self.w, self.d, uc, vc)
        self.geoms.append(Geom("sphere", (x, y, zc), (r,), rgba or self.rgba))

    def surface(self, u0, v0, u1, v1, z):
        x0, y0, x1, y1 = self._rect(u0, v0, u1, v1)
        self.surfaces.append(Surface(-1, x0, y0, x1, y1, z))


def _shade(rgba, f):
    return (rgba[0] * f, rgba[1] * f, rgba[2] * f, rgba[3])


def _build_receptacle(rng: np.random.Generator, cat: str, f: _Frame, h: float) -> None:
    w, d = f.w, f.d
    dark = _shade(f.rgba, 0.7)
    if cat in ("table", "coffee_table", "desk"):
        t = 0.04
        f.box(0, 0, h - t, w, d, h)
        leg = 0.05
        if cat == "desk":
            f.box(0.02, 0.02, 0, 0.02 + 0.35 * w, d - 0.02, h - t, dark)  # drawer pedestal
            f.box(w - 0.05, 0.02, 0, w - 0.02, d - 0.02, h - t, dark)
        else:
            for u in (0.03, w - 0.03 - leg):
                for v in (0.03, d - 0.03 - leg):
                    f.box(u, v, 0, u + leg, v + leg, h - t, dark)
        f.surface(0, 0, w, d, h)
    elif cat in ("counter", "cabinet", "dresser", "nightstand", "tv_stand", "sink"):
        t = 0.03
        f.box(0, 0, 0.0, w, d - 0.02, h - t, dark if cat != "sink" else f.rgba)
        f.box(0, 0, h - t, w, d, h)
        if cat == "sink":
            f.box(0.15 * w, 0.15, h - 0.005, 0.85 * w, d - 0.06, h + 0.002, (0.6, 0.65, 0.7, 1))
            f.cylinder(w / 2, 0.06, h, h + 0.22, 0.015, (0.7, 0.7, 0.72, 1))
            f.surface(0, 0.1, w, d, h)
        elif cat == "tv_stand":
            tv_w = min(w - 0.1, 1.2)
            f.box(
                (w - tv_w) / 2,
                0.04,
                h,
                (w + tv_w) / 2,
                0.09,
                h + tv_w * 0.55,
                (0.05, 0.05, 0.06, 1),
            )
            f.surface(0, 0.12, w, d, h)
        else:
            f.surface(0, 0, w, d, h)
    elif cat == "shelf":
        levels = int(rng.integers(2, 4))
        side, board, back = 0.02, 0.025, 0.01
        base = max(0.4, h / levels)
        zs = [base + (h - base) * k / (levels - 1) for k in range(levels)]
        f.box(0, 0, 0, side, d, h, dark)
        f.box(w - side, 0, 0, w, d, h, dark)
        f.box(side, 0, 0, w - side, back, h, dark)
        f.box(side, back, 0, w - side, d, zs[0] - board, dark)  # closed base under level 0
        for z in zs:
            f.box(side, back, z - board, w - side, d, z)
            f.surface(side, back, w - side, d, z)
    elif cat == "couch":
        arm, back_d = 0.15, 0.2
        f.box(0, 0, 0.08, w, d, h)
        f.box(0, 0, h, w, back_d, 0.85, dark)
        f.box(0, 0, h, arm, d, 0.62, dark)
        f.box(w - arm, 0, h, w, d, 0.62, dark)
        for u in (0.05, w - 0.1):
            for v in (0.05, d - 0.1):
                f.box(u, v, 0, u + 0.05, v + 0.05, 0.08, (0.15, 0.1, 0.05, 1))
        f.surface(arm, back_d, w - arm, d, h)
    elif cat == "bed":
        f.box(0, 0.06, 0, w, d, h - 0.2, (0.45, 0.33, 0.22, 1))
        f.box(0, 0.06, h - 0.2, w, d, h)
        f.box(0, 0, 0, w, 0.06, 1.0, (0.45, 0.33, 0.22, 1))
        f.box(0.1, 0.12, h, w - 0.1, 0.5, h + 0.1, (0.95, 0.95, 0.95, 1))  # pillow
        f.surface(0, 0.5, w, d, h)
    elif cat == "chair":
        t, leg = 0.04, 0.035
        f.box(0, 0, h - t, w, d, h)
        f.box(0, 0, h, w, 0.04, 0.9, dark)
        for u in (0.0, w - leg):
            for v in (0.0, d - leg):
                f.box(u, v, 0, u + leg, v + leg, h - t, dark)
        f.surface(0, 0.04, w, d, h)
    elif cat == "stool":
        r = min(w, d) / 2
        f.cylinder(w / 2, d / 2, h - 0.04, h, r)
        f.cylinder(w / 2, d / 2, 0.03, h - 0.04, 0.03, dark)
        f.cylinder(w / 2, d / 2, 0.0, 0.03, 0.8 * r, dark)
        s = r / math.sqrt(2)
        f.surface(w / 2 - s, d / 2 - s, w / 2 + s, d / 2 + s, h)
    else:  # pragma: no cover - guarded by RECEPTACLE_SPECS
        raise KeyError(cat)


def _build_clutter(rng: np.random.Generator, cat: str, f: _Frame, h: float) -> None:
    w = f.w
    c = w / 2
    if cat == "plant":
        pot_h = 0.3 * h
        f.cylinder(c, c, 0, pot_h, 0.3 * w, (0.55, 0.30, 0.20, 1))
        f.sphere(c, c, h - w / 2, w / 2)
    elif cat == "box":
        f.box(0, 0, 0, w, f.d, h)
    elif cat == "floor_lamp":
        f.cylinder(c, c, 0, 0.03, 0.4 * w, (0.2, 0.2, 0.2, 1))
        f.cylinder(c, c, 0.03, h - 0.25, 0.015, (0.2, 0.2, 0.2, 1))
        f.cylinder(c, c, h - 0.25, h, w / 2)
    else:  # trash_bin
        f.cylinder(c, c, 0, h, w / 2)


@dataclass
class _RoomSpace:
    """Free-space bookkeeping for placing furniture in one room."""

    interior: Rect  # wall faces
    blocked: list[Rect]  # door zones (hard)
    items: list[Rect]  # placed footprints (need CLEARANCE)

    def claim(
        self, rng: np.random.Generator, w: float, d: float, place: str
    ) -> tuple[int, float, float] | None:
        """A random spot (facing, x0, y0) for a ``w`` x ``d`` item (``place``: wall, free or
        any), recorded as taken; None when none fits."""
        spot = _sample_spot(rng, self, w, d, place)
        if spot is not None:
            facing, x0, y0 = spot
            fw, fd = _footprint_dims(facing, w, d)
            self.items.append((x0, y0, x0 + fw, y0 + fd))
        return spot

    def fits(self, fp: Rect, walls: tuple[bool, bool, bool, bool]) -> bool:
        """fp inside the room; at WALL_GAP from the walls it stands against (walls: xmin, ymin,
        xmax, ymax), CLEARANCE from the others; clear of door zones and other items."""
        ix0, iy0, ix1, iy1 = self.interior
        x0, y0, x1, y1 = fp
        gaps = (x0 - ix0, y0 - iy0, ix1 - x1, iy1 - y1)
        for g, against in zip(gaps, walls, strict=True):
            if g < WALL_GAP - 1e-9 or (not against and g < CLEARANCE):
                return False
        for b in self.blocked:
            if x0 < b[2] and b[0] < x1 and y0 < b[3] and b[1] < y1:
                return False
        for b in self.items:
            if (
                x0 < b[2] + CLEARANCE
                and b[0] - CLEARANCE < x1
                and y0 < b[3] + CLEARANCE
                and b[1] - CLEARANCE < y1
            ):
                return False
        return True


def _sample_spot(
    rng: np.random.Generator, space: _RoomSpace, w: float, d: float, place: str
) -> tuple[int, float, float] | None:
    """A random footprint (facing, x0, y0) that fits, or None after some tries."""
    ix0, iy0, ix1, iy1 = space.interior
    for _ in range(40):
        if place == "wall" or (place == "any" and rng.uniform() < 0.7):
            facing = int(rng.integers(4))
            fw, fd = _footprint_dims(facing, w, d)
            walls = [False] * 4
            if facing == 0:
                y0, walls[1] = iy0 + WALL_GAP, True
                x0 = rng.uniform(ix0 + WALL_GAP, ix1 - WALL_GAP - fw)
            elif facing == 1:
                y0, walls[3] = iy1 - WALL_GAP - fd, True
                x0 = rng.uniform(ix0 + WALL_GAP, ix1 - WALL_GAP - fw)
            elif facing == 2:
                x0, walls[0] = ix0 + WALL_GAP, True
                y0 = rng.uniform(iy0 + WALL_GAP, iy1 - WALL_GAP - fd)
            else:
                x0, walls[2] = ix1 - WALL_GAP - fw, True
                y0 = rng.uniform(iy0 + WALL_GAP, iy1 - WALL_GAP - fd)
            # Too close to a side wall to pass behind: push it into the corner.
            if facing < 2:
                if x0 - ix0 < CLEARANCE:
                    x0, walls[0] = ix0 + WALL_GAP, True
                if ix1 - (x0 + fw) < CLEARANCE:
                    x0, walls[2] = ix1 - WALL_GAP - fw, True
            else:
                if y0 - iy0 < CLEARANCE:
                    y0, walls[1] = iy0 + WALL_GAP, True
                if iy1 - (y0 + fd) < CLEARANCE:
                    y0, walls[3] = iy1 - WALL_GAP - fd, True
        else:
            facing = int(rng.integers(4))
            fw, fd = _footprint_dims(facing, w, d)
            lo_x, hi_x = ix0 + CLEARANCE, ix1 - CLEARANCE - fw
            lo_y, hi_y = iy0 + CLEARANCE, iy1 - CLEARANCE - fd
            if hi_x < lo_x or hi_y < lo_y:
                continue
            x0, y0 = rng.uniform(lo_x, hi_x), rng.uniform(lo_y, hi_y)
            walls = [False] * 4
        fp = (x0, y0, x0 + fw, y0 + fd)
        if fp[2] <= fp[0] or fp[3] <= fp[1]:
            continue
        if space.fits(fp, tuple(walls)):
            return facing, x0, y0
    return None

