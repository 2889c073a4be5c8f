"""Procedural multi-room houses for the MuJoCo simulator.

``generate_house(seed)`` builds a :class:`polo.types.House` from an integer seed:

1. Layout: the footprint (area ~ rooms x 14-24 m^2, at most ``max_size`` a side) is cut by a
   recursive partition into 3-10 axis-aligned rooms (splits snapped to 5 cm, every room at least
   ``min_room_dim`` wide). Room types are assigned by size (living room largest, bathrooms
   smallest, a long thin room may become the hallway).
2. Doors: rooms that share a long enough wall are adjacency candidates; a random spanning tree of
   doors makes every room reachable, extra doors are added with ``extra_door_prob``.
3. Walls: 2.5 m high, 0.1 m thick boxes centred on the room boundaries, with 0.9-1.2 m gaps at
   the doors.
4. Furniture by room type: receptacles stand against a wall (``WALL_GAP`` from its face) or free,
   at least ``CLEARANCE`` from each other and from walls they do not stand against, and never in a
   door's approach zone, so the robot (0.17 m radius) can walk around everything. Clutter
   (plants, boxes, lamps, bins) follows the same rules.
5. Small objects rest exactly on receptacle surfaces (table tops, shelf levels, seats), drawn from
   object/receptacle and object/room co-occurrence priors.

Every instance (floor per room, wall pieces, receptacles, clutter, objects) gets an
:class:`Instance`; the MJCF is built as a string where geom ``i{id}_g{k}`` belongs to instance
``id`` and each small object sits in its own body ``b{id}`` (so line-of-sight rays can exclude it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from polo.errors import ConfigError, check_range
from polo.types import Door, House, Instance, Kind, Room, Surface

WALL_HEIGHT = 2.5
WALL_THICKNESS = 0.1
WALL_GAP = 0.05  # furniture backs stand this far from a wall face
CLEARANCE = 0.55  # free gap between footprints (robot diameter 0.34 m + margin)
DOOR_ZONE_DEPTH = 1.0  # door approach zone depth into each room
DOOR_ZONE_SIDE = 0.25  # door approach zone extra width on each side of the gap
DOOR_END_MARGIN = 0.35  # min distance from a door edge to the end of its wall segment
SNAP = 0.05  # layout coordinates snap to this (the default navigation resolution)

ROOM_TYPES = ("kitchen", "living_room", "bedroom", "bathroom", "dining_room", "office", "hallway")

# Receptacle footprint (w along its wall, d away from it) and top height ranges (m), placement.
RECEPTACLE_SPECS: dict[str, dict] = {
    "table": dict(w=(1.0, 1.7), d=(0.7, 0.95), h=(0.72, 0.78), place="free"),
    "coffee_table": dict(w=(0.8, 1.2), d=(0.45, 0.7), h=(0.4, 0.48), place="free"),
    "desk": dict(w=(1.0, 1.5), d=(0.55, 0.75), h=(0.72, 0.76), place="wall"),
    "counter": dict(w=(1.2, 2.4), d=(0.6, 0.65), h=(0.88, 0.92), place="wall"),
    "sink": dict(w=(0.6, 1.0), d=(0.5, 0.6), h=(0.82, 0.9), place="wall"),
    "cabinet": dict(w=(0.6, 1.2), d=(0.4, 0.55), h=(0.8, 1.0), place="wall"),
    "dresser": dict(w=(0.8, 1.4), d=(0.45, 0.55), h=(0.75, 0.95), place="wall"),
    "nightstand": dict(w=(0.4, 0.55), d=(0.35, 0.45), h=(0.5, 0.6), place="wall"),
    "tv_stand": dict(w=(1.0, 1.6), d=(0.4, 0.5), h=(0.45, 0.55), place="wall"),
    "shelf": dict(w=(0.6, 1.2), d=(0.3, 0.4), h=(1.0, 1.4), place="wall"),
    "couch": dict(w=(1.6, 2.3), d=(0.8, 0.95), h=(0.42, 0.48), place="wall"),
    "bed": dict(w=(1.0, 1.8), d=(1.95, 2.1), h=(0.5, 0.6), place="wall"),
    "chair": dict(w=(0.42, 0.5), d=(0.42, 0.5), h=(0.44, 0.48), place="free"),
    "stool": dict(w=(0.32, 0.4), d=(0.32, 0.4), h=(0.45, 0.72), place="free"),
}
RECEPTACLE_CATEGORIES = tuple(RECEPTACLE_SPECS)

# Per room type: (receptacle, min count, max count), biggest first.
ROOM_RECIPES: dict[str, list[tuple[str, int, int]]] = {
    "kitchen": [
        ("counter", 1, 3),
        ("table", 0, 1),
        ("sink", 1, 1),
        ("cabinet", 0, 2),
        ("shelf", 0, 1),
        ("stool", 0, 2),
    ],
    "living_room": [
        ("couch", 1, 2),
        ("tv_stand", 0, 1),
        ("coffee_table", 1, 1),
        ("shelf", 1, 2),
        ("table", 0, 1),
        ("cabinet", 0, 1),
        ("chair", 0, 2),
    ],
    "bedroom": [
        ("bed", 1, 1),
        ("dresser", 0, 1),
        ("desk", 0, 1),
        ("nightstand", 1, 2),
        ("shelf", 0, 1),
        ("chair", 0, 1),
    ],
    "bathroom": [("sink", 1, 1), ("cabinet", 0, 1), ("shelf", 0, 1), ("stool", 0, 1)],
    "dining_room": [
        ("table", 1, 1),
        ("counter", 0, 1),
        ("cabinet", 0, 1),
        ("shelf", 0, 1),
        ("chair", 2, 4),
    ],
    "office": [
        ("desk", 1, 2),
        ("shelf", 1, 2),
        ("cabinet", 0, 1),
        ("chair", 1, 2),
        ("couch", 0, 1),
    ],
    "hallway": [("shelf", 0, 1), ("cabinet", 1, 1), ("stool", 0, 1)],
}

# Small target objects: shape and size ranges (m). box: (x, y, z); cylinder: (radius, height);
# sphere: (radius,). Largest extent is 5-20 cm.
OBJECT_SPECS: dict[str, tuple[str, tuple[tuple[float, float], ...]]] = {
    "cup": ("cylinder", ((0.035, 0.045), (0.08, 0.11))),
    "bowl": ("cylinder", ((0.06, 0.09), (0.05, 0.08))),
    "apple": ("sphere", ((0.035, 0.045),)),
    "teapot": ("cylinder", ((0.06, 0.08), (0.12, 0.16))),
    "cellphone": ("box", ((0.07, 0.08), (0.14, 0.16), (0.008, 0.012))),
    "book": ("box", ((0.13, 0.17), (0.18, 0.2), (0.02, 0.05))),
    "bottle": ("cylinder", ((0.03, 0.04), (0.17, 0.2))),
    "toy": ("box", ((0.06, 0.12), (0.06, 0.12), (0.06, 0.12))),
    "shoe": ("box", ((0.08, 0.1), (0.18, 0.2), (0.07, 0.1))),
    "vase": ("cylinder", ((0.04, 0.07), (0.12, 0.2))),
}
OBJECT_CATEGORIES = tuple(OBJECT_SPECS)

# Co-occurrence prior: relative weight of object category on receptacle category (0 = never).
OBJECT_ON_RECEPTACLE: dict[str, dict[str, float]] = {
    "cup": dict(table=3, counter=3, desk=2, coffee_table=2, shelf=1, sink=1, nightstand=1),
    "bowl": dict(table=3, counter=3, sink=2, shelf=1, coffee_table=1, cabinet=1),
    "apple": dict(table=2, counter=3, coffee_table=1),
    "teapot": dict(counter=3, table=2, shelf=1, cabinet=1),
    "cellphone": dict(desk=3, nightstand=3, couch=2, bed=2, coffee_table=2, table=1, tv_stand=1),
    "book": dict(
        shelf=4, desk=3, nightstand=2, coffee_table=2, bed=1, couch=1, table=1, dresser=1, chair=1
    ),
    "bottle": dict(counter=3, table=2, sink=2, cabinet=1, shelf=1, desk=1),
    "toy": dict(bed=2, couch=2, shelf=2, coffee_table=1, chair=1, stool=1, dresser=1),
    "shoe": dict(shelf=2, stool=1, chair=1, cabinet=1),
    "vase": dict(
        shelf=3, cabinet=2, tv_stand=2, dresser=2, table=2, coffee_table=1, nightstand=1, counter=1
    ),
}
# Room factor on top of the receptacle prior (default 1).
OBJECT_IN_ROOM: dict[str, dict[str, float]] = {
    "kitchen": dict(cup=2, bowl=2, apple=2, teapot=2, bottle=2, book=0.3, shoe=0.2, toy=0.3),
    "bathroom": dict(bottle=3, cup=2, apple=0.1, teapot=0.1, book=0.3),
    "bedroom": dict(book=2, toy=2, cellphone=2, shoe=2, apple=0.3, teapot=0.2),
    "office": dict(book=3, cellphone=2, cup=2, toy=0.3),
    "dining_room": dict(bowl=2, cup=2, teapot=2, vase=2, apple=2),
    "living_room": dict(vase=2, book=2, toy=2, cellphone=2),
    "hallway": dict(shoe=4, vase=2),
}
# Expected objects per m^2 of surface, and a cap per surface.
OBJECT_DENSITY = 2.0
OBJECT_RATE: dict[str, float] = {"chair": 0.3, "stool": 0.4, "bed": 0.5, "couch": 0.6}

CLUTTER_SPECS: dict[str, dict] = {
    "plant": dict(w=(0.35, 0.55), h=(0.7, 1.2)),
    "box": dict(w=(0.3, 0.6), h=(0.25, 0.5)),
    "floor_lamp": dict(w=(0.35, 0.45), h=(1.5, 1.7)),
    "trash_bin": dict(w=(0.26, 0.34), h=(0.3, 0.45)),
}
CLUTTER_CATEGORIES = tuple(CLUTTER_SPECS)
ROOM_CLUTTER: dict[str, list[tuple[str, int, int]]] = {
    "kitchen": [("trash_bin", 0, 1), ("plant", 0, 1)],
    "living_room": [("plant", 1, 2), ("floor_lamp", 0, 1), ("box", 0, 1)],
    "bedroom": [("plant", 0, 1), ("box", 0, 2), ("floor_lamp", 0, 1)],
    "bathroom": [("trash_bin", 0, 1)],
    "dining_room": [("plant", 0, 2)],
    "office": [("box", 0, 2), ("trash_bin", 0, 1), ("plant", 0, 1)],
    "hallway": [("plant", 0, 1), ("box", 0, 1)],
}

CATEGORY_RGBA: dict[str, tuple[float, float, float, float]] = {
    "floor": (0.76, 0.70, 0.60, 1),
    "wall": (0.92, 0.91, 0.88, 1),
    "table": (0.55, 0.36, 0.20, 1),
    "coffee_table": (0.45, 0.30, 0.18, 1),
    "desk": (0.62, 0.48, 0.30, 1),
    "counter": (0.80, 0.80, 0.78, 1),
    "sink": (0.85, 0.88, 0.92, 1),
    "cabinet": (0.60, 0.52, 0.42, 1),
    "dresser": (0.50, 0.40, 0.32, 1),
    "nightstand": (0.58, 0.44, 0.30, 1),
    "tv_stand": (0.25, 0.25, 0.27, 1),
    "shelf": (0.70, 0.56, 0.38, 1),
    "couch": (0.30, 0.38, 0.55, 1),
    "bed": (0.85, 0.82, 0.75, 1),
    "chair": (0.40, 0.28, 0.18, 1),
    "stool": (0.35, 0.35, 0.38, 1),
    "plant": (0.20, 0.55, 0.25, 1),
    "box": (0.72, 0.58, 0.38, 1),
    "floor_lamp": (0.90, 0.88, 0.70, 1),
    "trash_bin": (0.40, 0.42, 0.40, 1),
    "cup": (0.95, 0.95, 0.95, 1),
    "bowl": (0.85, 0.30, 0.25, 1),
    "apple": (0.80, 0.10, 0.10, 1),
    "teapot": (0.30, 0.55, 0.70, 1),
    "cellphone": (0.10, 0.10, 0.12, 1),
    "book": (0.20, 0.30, 0.70, 1),
    "bottle": (0.20, 0.60, 0.35, 1),
    "toy": (0.95, 0.75, 0.10, 1),
    "shoe": (0.45, 0.25, 0.15, 1),
    "vase": (0.60, 0.30, 0.60, 1),
}


@dataclass
class Geom:
    """One MJCF geom in world coordinates. box: size = half extents; cylinder: (r, half height);
    sphere: (r,)."""

    type: str
    pos: tuple[float, float, float]
    size: tuple[float, ...]
    rgba: tuple[float, float, float, float]

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        p = np.asarray(self.pos)
        if self.type == "box":
            h = np.asarray(self.size)
        elif self.type == "cylinder":
            h = np.array([self.size[0], self.size[0], self.size[1]])
        else:
            h = np.full(3, self.size[0])
        return p - h, p + h


@dataclass
class HouseBuilder:
    """Accumulates instances and their geoms; ``finish`` makes the House (MJCF + obstacles).

    Used by ``generate_house`` and by tests that build small scenes by hand."""

    instances: dict[int, Instance] = field(default_factory=dict)
    geoms: dict[int, list[Geom]] = field(default_factory=dict)

    def add(
        self,
        category: str,
        kind: Kind,
        room: int,
        geoms: list[Geom],
        support_id: int = -1,
        surfaces: tuple[Surface, ...] = (),
    ) -> int:
        iid = len(self.instances)
        lo = np.min([g.aabb()[0] for g in geoms], axis=0)
        hi = np.max([g.aabb()[1] for g in geoms], axis=0)
        surfaces = tuple(Surface(iid, s.xmin, s.ymin, s.xmax, s.ymax, s.z) for s in surfaces)
        self.instances[iid] = Instance(
            instance_id=iid,
            category=category,
            kind=kind,
            room=room,
            aabb_min=tuple(float(v) for v in lo),
            aabb_max=tuple(float(v) for v in hi),
            support_id=support_id,
            surfaces=surfaces,
        )
        self.geoms[iid] = geoms
        return iid

    def finish(
        self,
        seed: int,
        rooms: list[Room],
        doors: list[Door],
        bounds: tuple[float, float, float, float],
        robot_height: float = 1.4,
    ) -> House:
        obstacles = np.array(
            [
                (i.aabb_min[0], i.aabb_min[1], i.aabb_max[0], i.aabb_max[1])
                for i in self.instances.values()
                if i.kind in (Kind.WALL, Kind.RECEPTACLE, Kind.CLUTTER)
                and i.aabb_min[2] < robot_height
                and i.aabb_max[2] > 0.1
            ],
            dtype=np.float64,
        ).reshape(-1, 4)
        mjcf = house_mjcf(f"house_{seed}", self.instances, self.geoms, bounds)
        return House(
            seed=int(seed),
            rooms=rooms,
            doors=doors,
            instances=self.instances,
            bounds=bounds,
            mjcf=mjcf,
            obstacles=obstacles,
        )


def _snap(v: float) -> float:
    return round(round(v / SNAP) * SNAP, 6)


def box_geom(x0, y0, z0, x1, y1, z1, rgba=(0.5, 0.5, 0.5, 1.0)) -> Geom:
    """A box geom from its corners."""
    return Geom(
        "box",
        ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2),
        ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2),
        rgba,
    )


# ---------------------------------------------------------------------------------------------
# Layout


def _partition(
    rng: np.random.Generator, n: int, width: float, depth: float, min_dim: float
) -> list[tuple[float, float, float, float]] | None:
    """Recursive partition of [0, width] x [0, depth] into n rectangles (or None)."""
    rects = [(0.0, 0.0, width, depth)]
    while len(rects) < n:
        order = sorted(
            range(len(rects)),
            key=lambda i: (
                -(rects[i][2] - rects[i][0]) * (rects[i][3] - rects[i][1]) * rng.uniform(0.7, 1.3)
            ),
        )
        for i in order:
            x0, y0, x1, y1 = rects[i]
            w, h = x1 - x0, y1 - y0
            along_x = w >= h if abs(w - h) > 0.5 else bool(rng.integers(2))
            span = w if along_x else h
            if span < 2 * min_dim:
                along_x = not along_x
                span = w if along_x else h
                if span < 2 * min_dim:
                    continue
            lo, hi = min_dim, span - min_dim
            cut = _snap(float(np.clip(rng.uniform(0.35, 0.65) * span, lo, hi)))
            cut = min(max(cut, _snap(lo + SNAP / 2)), hi)
            if along_x:
                new = [(x0, y0, x0 + cut, y1), (x0 + cut, y0, x1, y1)]
            else:
                new = [(x0, y0, x1, y0 + cut), (x0, y0 + cut, x1, y1)]
            rects[i : i + 1] = new
            break
        else:
            return None
    return rects


def _assign_room_types(rng: np.random.Generator, rects) -> list[str]:
    n = len(rects)
    areas = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in rects])
    aspect = np.array(
        [max(r[2] - r[0], r[3] - r[1]) / min(r[2] - r[0], r[3] - r[1]) for r in rects]
    )
    types: list[str | None] = [None] * n
    free = set(range(n))
    if n >= 6 and aspect.max() >= 1.9:
        i = int(np.argmax(aspect))
        types[i] = "hallway"
        free.discard(i)
    wanted = ["living_room", "kitchen", "bedroom", "bathroom"][: max(3, min(4, n))]
    extras = ["bedroom", "dining_room", "office", "bathroom", "bedroom", "office", "dining_room"]
    rng.shuffle(extras)
    wanted += extras[: len(free) - len(wanted)]
    by_area = sorted(free, key=lambda i: areas[i])
    for t in [t for t in wanted if t == "bathroom"]:
        types[by_area.pop(0)] = t
    types[by_area.pop()] = "living_room"
    rest = [t for t in wanted if t not in ("bathroom",)]
    rest.remove("living_room")
    rng.shuffle(rest)
    for i, t in zip(by_area, rest, strict=False):
        types[i] = t
    return [t or "office" for t in types]


def _shared_walls(rects, min_len: float):
    """Pairs of rooms sharing a wall segment >= min_len: (i, j, axis, coord, lo, hi)."""
    out = []
    eps = 1e-6
    for i, a in enumerate(rects):
        for j in range(i + 1, len(rects)):
            b = rects[j]
            for coord_a, coord_b, axis in (
                (a[2], b[0], "y"),
                (b[2], a[0], "y"),
                (a[3], b[1], "x"),
                (b[3], a[1], "x"),
            ):
                if abs(coord_a - coord_b) > eps:
                    continue
                if axis == "y":  # wall runs along y at x = coord
                    lo, hi = max(a[1], b[1]), min(a[3], b[3])
                else:
                    lo, hi = max(a[0], b[0]), min(a[2], b[2])
                if hi - lo >= min_len:
                    out.append((i, j, axis, coord_a, lo, hi))
    return out


def _place_doors(rng, rects, door_width, extra_door_prob) -> list[Door] | None:
    min_len = door_width[1] + 2 * DOOR_END_MARGIN + WALL_THICKNESS
    cands = _shared_walls(rects, min_len)
    parent = list(range(len(rects)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    chosen = []
    for k in rng.permutation(len(cands)):
        i, j = cands[k][0], cands[k][1]
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[ri] = rj
            chosen.append(cands[k])
        elif rng.uniform() < extra_door_prob:
            if not any({c[0], c[1]} == {i, j} for c in chosen):
                chosen.append(cands[k])
    if len({find(i) for i in range(len(rects))}) != 1:
        return None
    doors = []
    for i, j, axis, coord, lo, hi in chosen:
        w = _snap(rng.uniform(*door_width))
        w = float(np.clip(w, door_width[0], door_width[1]))
        m = WALL_THICKNESS / 2 + DOOR_END_MARGIN + w / 2
        c = _snap(rng.uniform(lo + m, hi - m))
        c = float(np.clip(c, lo + m, hi - m))
        if axis == "y":
            doors.append(Door(x=coord, y=c, width=w, axis="y", rooms=(i, j)))
        else:
            doors.append(Door(x=c, y=coord, width=w, axis="x", rooms=(i, j)))
    return doors


def _wall_boxes(rects, doors) -> list[tuple[float, float, float, float]]:
    """Wall footprints (xmin, ymin, xmax, ymax): room boundaries minus door gaps."""
    lines: dict[tuple[str, float], list[list[float]]] = {}
    for x0, y0, x1, y1 in rects:
        for axis, coord, lo, hi in (
            ("x", y0, x0, x1),
            ("x", y1, x0, x1),
            ("y", x0, y0, y1),
            ("y", x1, y0, y1),
        ):
            lines.setdefault((axis, round(coord, 6)), []).append([lo, hi])
    t = WALL_THICKNESS / 2
    out = []
    for (axis, coord), ivs in sorted(lines.items()):
        ivs.sort()
        merged = [ivs[0][:]]
        for lo, hi in ivs[1:]:
            if lo <= merged[-1][1] + 1e-6:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        gaps = sorted(
            (
                (d.y if axis == "y" else d.x) - d.width / 2,
                (d.y if axis == "y" else d.x) + d.width / 2,
            )
            for d in doors
            if d.axis == axis and abs((d.x if axis == "y" else d.y) - coord) < 1e-6
        )
        for lo, hi in merged:
            pieces = [[lo - t, hi + t]]
            for g0, g1 in gaps:
                nxt = []
                for a, b in pieces:
                    if g1 <= a or g0 >= b:
                        nxt.append([a, b])
                        continue
                    if g0 - a > 1e-3:
                        nxt.append([a, g0])
                    if b - g1 > 1e-3:
                        nxt.append([g1, b])
                pieces = nxt
            for a, b in pieces:
                if axis == "x":
                    out.append((a, coord - t, b, coord + t))
                else:
                    out.append((coord - t, a, coord + t, b))
    return out


# ---------------------------------------------------------------------------------------------
# Furniture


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


def _build_receptacle(rng, cat: str, f: _Frame, h: float) -> None:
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


def _build_clutter(rng, cat: str, f: _Frame, h: float) -> None:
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

    interior: tuple[float, float, float, float]  # wall faces
    blocked: list[tuple[float, float, float, float]]  # door zones (hard)
    items: list[tuple[float, float, float, float]]  # placed footprints (need CLEARANCE)

    def fits(self, fp, walls: tuple[bool, bool, bool, bool]) -> bool:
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


def _sample_spot(rng, space: _RoomSpace, w: float, d: float, place: str):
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


def _place_objects(
    rng, b: HouseBuilder, recp_id: int, room: int, room_type: str, max_objects: int
) -> int:
    """Drop small objects on each surface of a receptacle; returns how many were placed."""
    inst = b.instances[recp_id]
    cat = inst.category
    weights = np.array(
        [
            OBJECT_ON_RECEPTACLE[o].get(cat, 0.0) * OBJECT_IN_ROOM.get(room_type, {}).get(o, 1.0)
            for o in OBJECT_CATEGORIES
        ]
    )
    if weights.sum() <= 0:
        return 0
    weights = weights / weights.sum()
    levels = sorted(inst.surfaces, key=lambda s: s.z)
    placed_total = 0
    for k, s in enumerate(levels):
        clear_h = (levels[k + 1].z - 0.025 - s.z - 0.03) if k + 1 < len(levels) else 1.0
        rate = OBJECT_RATE.get(cat, OBJECT_DENSITY * s.area)
        n = min(int(rng.poisson(min(rate, 3.0))), 4, max_objects - placed_total)
        taken: list[tuple[float, float, float, float]] = []
        for _ in range(n):
            cat_o = OBJECT_CATEGORIES[int(rng.choice(len(OBJECT_CATEGORIES), p=weights))]
            shape, ranges = OBJECT_SPECS[cat_o]
            dims = [rng.uniform(*r) for r in ranges]
            if shape == "box":
                hx, hy, hz = dims[0] / 2, dims[1] / 2, dims[2] / 2
                if rng.uniform() < 0.5:
                    hx, hy = hy, hx
            elif shape == "cylinder":
                hx = hy = dims[0]
                hz = dims[1] / 2
            else:
                hx = hy = hz = dims[0]
            if 2 * hz > clear_h:
                continue
            margin = 0.02
            if s.xmax - s.xmin < 2 * (hx + margin) or s.ymax - s.ymin < 2 * (hy + margin):
                continue
            for _try in range(10):
                x = rng.uniform(s.xmin + hx + margin, s.xmax - hx - margin)
                y = rng.uniform(s.ymin + hy + margin, s.ymax - hy - margin)
                fp = (x - hx, y - hy, x + hx, y + hy)
                if all(
                    fp[0] > t[2] + 0.03
                    or t[0] > fp[2] + 0.03
                    or fp[1] > t[3] + 0.03
                    or t[1] > fp[3] + 0.03
                    for t in taken
                ):
                    break
            else:
                continue
            taken.append(fp)
            z = s.z + hz
            rgba = CATEGORY_RGBA[cat_o]
            if shape == "box":
                g = Geom("box", (x, y, z), (hx, hy, hz), rgba)
            elif shape == "cylinder":
                g = Geom("cylinder", (x, y, z), (hx, hz), rgba)
            else:
                g = Geom("sphere", (x, y, z), (hx,), rgba)
            b.add(cat_o, Kind.OBJECT, room, [g], support_id=recp_id)
            placed_total += 1
    return placed_total


# ---------------------------------------------------------------------------------------------
# Public API


def check_house_params(
    *,
    min_rooms: int = 5,
    max_rooms: int = 10,
    room_area: tuple[float, float] = (14.0, 24.0),
    max_size: float = 20.0,
    min_room_dim: float = 2.6,
    door_width: tuple[float, float] = (0.9, 1.2),
    extra_door_prob: float = 0.3,
    max_objects_per_receptacle: int = 6,
    robot_height: float = 1.4,
    clutter: bool = True,
    min_receptacles: int = 15,
) -> None:
    """Raise ConfigError (naming ``sim.<key>``) for out-of-range house parameters."""
    check_range("sim.min_rooms", min_rooms, 3, 10)
    check_range("sim.max_rooms", max_rooms, min_rooms, 10)
    check_range("sim.room_area[0]", room_area[0], 6.0)
    check_range("sim.room_area[1]", room_area[1], room_area[0])
    check_range("sim.max_size", max_size, 6.0, 60.0)
    check_range("sim.min_room_dim", min_room_dim, 2.0, 6.0)
    check_range("sim.door_width[0]", door_width[0], 0.6, 2.0)
    check_range("sim.door_width[1]", door_width[1], door_width[0], 2.0)
    check_range("sim.extra_door_prob", extra_door_prob, 0.0, 1.0)
    check_range("sim.max_objects_per_receptacle", max_objects_per_receptacle, 0, 100)
    check_range("sim.min_receptacles", min_receptacles, 0, 200)
    if len(room_area) != 2 or len(door_width) != 2:
        raise ConfigError("sim.room_area/door_width", "expected [min, max] pairs")
    if min_rooms * room_area[0] > max_size**2:
        raise ConfigError("sim.max_size", f"{max_size} m is too small for {min_rooms} rooms")


def generate_house(
    seed: int,
    *,
    min_rooms: int = 5,
    max_rooms: int = 10,
    room_area: tuple[float, float] = (14.0, 24.0),
    max_size: float = 20.0,
    min_room_dim: float = 2.6,
    door_width: tuple[float, float] = (0.9, 1.2),
    extra_door_prob: float = 0.3,
    clutter: bool = True,
    max_objects_per_receptacle: int = 6,
    min_receptacles: int = 15,
    robot_height: float = 1.4,
) -> House:
    """A seeded procedural house (see the module docstring). Same seed + params -> same house."""
    check_house_params(
        min_rooms=min_rooms,
        max_rooms=max_rooms,
        room_area=room_area,
        max_size=max_size,
        min_room_dim=min_room_dim,
        door_width=door_width,
        extra_door_prob=extra_door_prob,
        max_objects_per_receptacle=max_objects_per_receptacle,
        robot_height=robot_height,
        min_receptacles=min_receptacles,
    )
    rng = np.random.default_rng([int(seed), 0x501])
    n_rooms = int(rng.integers(min_rooms, max_rooms + 1))
    for _attempt in range(50):
        area = n_rooms * rng.uniform(*room_area)
        aspect = rng.uniform(0.75, 1.35)
        width = _snap(min(math.sqrt(area * aspect), max_size))
        depth = _snap(min(area / width, max_size))
        rects = _partition(rng, n_rooms, width, depth, min_room_dim)
        if rects is None:
            continue
        doors = _place_doors(rng, rects, door_width, extra_door_prob)
        if doors is not None:
            break
    else:  # pragma: no cover - the partition nearly always succeeds
        raise RuntimeError(f"house {seed}: no valid layout in 50 attempts")
    types = _assign_room_types(rng, rects)
    rooms = [Room(i, t, *r) for i, (t, r) in enumerate(zip(types, rects, strict=True))]

    b = HouseBuilder()
    for r in rooms:
        b.add(
            "floor",
            Kind.FLOOR,
            r.room_id,
            [box_geom(r.xmin, r.ymin, -0.02, r.xmax, r.ymax, 0.0, _floor_rgba(r.room_type))],
        )
    for x0, y0, x1, y1 in _wall_boxes(rects, doors):
        b.add(
            "wall",
            Kind.WALL,
            -1,
            [box_geom(x0, y0, 0.0, x1, y1, WALL_HEIGHT, CATEGORY_RGBA["wall"])],
        )

    t = WALL_THICKNESS / 2
    spaces = []
    for r in rooms:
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
        spaces.append(_RoomSpace((r.xmin + t, r.ymin + t, r.xmax - t, r.ymax - t), zones, []))

    def add_receptacle(r: Room, cat: str) -> bool:
        spec = RECEPTACLE_SPECS[cat]
        w, d, h = (rng.uniform(*spec["w"]), rng.uniform(*spec["d"]), rng.uniform(*spec["h"]))
        if cat == "stool":
            d = w
        place = spec["place"]
        if cat == "couch" and r.room_type == "living_room":
            place = "any"
        space = spaces[r.room_id]
        spot = _sample_spot(rng, space, w, d, place)
        if spot is None:
            return False
        facing, x0, y0 = spot
        fw, fd = _footprint_dims(facing, w, d)
        space.items.append((x0, y0, x0 + fw, y0 + fd))
        rgba = CATEGORY_RGBA[cat]
        jitter = rng.uniform(0.85, 1.1)
        f = _Frame(facing, x0, y0, w, d, tuple(min(1.0, c * jitter) for c in rgba[:3]) + (1.0,))
        _build_receptacle(rng, cat, f, h)
        rid = b.add(cat, Kind.RECEPTACLE, r.room_id, f.geoms, surfaces=tuple(f.surfaces))
        _place_objects(rng, b, rid, r.room_id, r.room_type, max_objects_per_receptacle)
        return True

    n_recp = 0
    for r in rooms:
        for cat, lo, hi in ROOM_RECIPES[r.room_type]:
            for _ in range(int(rng.integers(lo, hi + 1))):
                n_recp += add_receptacle(r, cat)
    # top up small houses to min_receptacles with more furniture from the room recipes
    areas = np.array([r.area for r in rooms])
    for _ in range(60):
        if n_recp >= min_receptacles:
            break
        r = rooms[int(rng.choice(len(rooms), p=areas / areas.sum()))]
        recipe = ROOM_RECIPES[r.room_type]
        n_recp += add_receptacle(r, recipe[int(rng.integers(len(recipe)))][0])
    if clutter:
        for r in rooms:
            space = spaces[r.room_id]
            for cat, lo, hi in ROOM_CLUTTER[r.room_type]:
                for _ in range(int(rng.integers(lo, hi + 1))):
                    spec = CLUTTER_SPECS[cat]
                    w, h = rng.uniform(*spec["w"]), rng.uniform(*spec["h"])
                    d = w if cat != "box" else rng.uniform(*spec["w"])
                    spot = _sample_spot(rng, space, w, d, "wall")
                    if spot is None:
                        continue
                    facing, x0, y0 = spot
                    fw, fd = _footprint_dims(facing, w, d)
                    space.items.append((x0, y0, x0 + fw, y0 + fd))
                    f = _Frame(facing, x0, y0, w, d, CATEGORY_RGBA[cat])
                    _build_clutter(rng, cat, f, h)
                    b.add(cat, Kind.CLUTTER, r.room_id, f.geoms)

    bounds = (0.0, 0.0, float(width), float(depth))
    return b.finish(seed, rooms, doors, bounds, robot_height)


_FLOOR_RGBA = {
    "kitchen": (0.82, 0.80, 0.74, 1),
    "living_room": (0.70, 0.56, 0.40, 1),
    "bedroom": (0.66, 0.52, 0.38, 1),
    "bathroom": (0.80, 0.84, 0.86, 1),
    "dining_room": (0.68, 0.54, 0.38, 1),
    "office": (0.60, 0.55, 0.50, 1),
    "hallway": (0.74, 0.66, 0.55, 1),
}


def _floor_rgba(room_type: str):
    return _FLOOR_RGBA.get(room_type, CATEGORY_RGBA["floor"])


def _fmt(v) -> str:
    return " ".join(f"{float(x):.5g}" for x in v)


def house_mjcf(
    name: str,
    instances: dict[int, Instance],
    geoms: dict[int, list[Geom]],
    bounds: tuple[float, float, float, float],
) -> str:
    """MJCF text for a house: static geoms named ``i{instance}_g{k}``, small objects in their own
    body ``b{instance}``, one camera ``robot_camera`` the simulator moves every step.

    ``statistic extent=1`` makes ``visual/map znear/zfar`` absolute metres (0.02 m / 60 m), so the
    10 m depth range is far inside the clip range. Geoms have no contacts (motion is kinematic).
    """
    cx, cy = (bounds[0] + bounds[2]) / 2, (bounds[1] + bounds[3]) / 2
    lines = [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian"/>',
        '  <statistic extent="1" center="0 0 1"/>',
        "  <visual>",
        '    <global offwidth="640" offheight="640"/>',
        '    <map znear="0.02" zfar="60"/>',
        '    <quality shadowsize="0" offsamples="0"/>',
        '    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5" specular="0 0 0"/>',
        "  </visual>",
        '  <default><geom contype="0" conaffinity="0" group="0"/></default>',
        "  <worldbody>",
        f'    <light name="sun" directional="true" pos="{cx:.3f} {cy:.3f} 10" dir="0.3 0.2 -1"'
        ' diffuse="0.25 0.25 0.25" specular="0 0 0" castshadow="false"/>',
        '    <camera name="robot_camera" pos="0 0 1.31" fovy="54"/>',
    ]
    for iid, inst in instances.items():
        parts = []
        for k, g in enumerate(geoms[iid]):
            parts.append(
                f'<geom name="i{iid}_g{k}" type="{g.type}" pos="{_fmt(g.pos)}" '
                f'size="{_fmt(g.size)}" rgba="{_fmt(g.rgba)}"/>'
            )
        if inst.kind == Kind.OBJECT:
            lines.append(f'    <body name="b{iid}">' + "".join(parts) + "</body>")
        else:
            lines += ["    " + p for p in parts]
    lines += ["  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"
