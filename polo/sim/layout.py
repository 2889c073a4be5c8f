"""House layout: the footprint, its rooms, their types, the doors and the wall pieces.

1. The footprint (area ~ rooms x ``room_area``, at most ``max_size`` a side) is cut by a recursive
   partition into ``min_rooms``-``max_rooms`` axis-aligned rooms (splits snapped to ``SNAP``,
   every room at least ``min_room_dim`` wide).
2. Room types are assigned by size (living room largest, bathrooms smallest, a long thin room may
   become the hallway).
3. Rooms that share a long enough wall are door candidates; a random spanning tree of doors makes
   every room reachable, extra doors are added with ``extra_door_prob``.
4. Walls are ``WALL_THICKNESS`` boxes centred on the room boundaries, with gaps at the doors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from polo.sim.catalogue import WALL_THICKNESS
from polo.types import Door, Room

if TYPE_CHECKING:
    from polo.sim.params import HouseParams

DOOR_END_MARGIN = 0.35  # min distance from a door edge to the end of its wall segment
SNAP = 0.05  # layout coordinates snap to this (the default navigation resolution)

Rect = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax


@dataclass(frozen=True)
class Layout:
    """The rooms, doors and wall footprints of a house, inside ``bounds``."""

    rooms: list[Room]
    doors: list[Door]
    walls: list[Rect]
    bounds: Rect


def make_layout(rng: np.random.Generator, seed: int, params: HouseParams) -> Layout:
    """A random layout (see the module docstring); ``seed`` only names the house in errors."""
    n_rooms = int(rng.integers(params.min_rooms, params.max_rooms + 1))
    for _attempt in range(50):
        area = n_rooms * rng.uniform(*params.room_area)
        aspect = rng.uniform(0.75, 1.35)
        width = snap(min(math.sqrt(area * aspect), params.max_size))
        depth = snap(min(area / width, params.max_size))
        rects = _partition(rng, n_rooms, width, depth, params.min_room_dim)
        if rects is None:
            continue
        doors = _place_doors(rng, rects, params.door_width, params.extra_door_prob)
        if doors is not None:
            break
    else:  # pragma: no cover - the partition nearly always succeeds
        raise RuntimeError(f"house {seed}: no valid layout in 50 attempts")
    types = _assign_room_types(rng, rects)
    rooms = [Room(i, t, *r) for i, (t, r) in enumerate(zip(types, rects, strict=True))]
    return Layout(rooms, doors, _wall_boxes(rects, doors), (0.0, 0.0, float(width), float(depth)))


def snap(v: float) -> float:
    """``v`` rounded to the layout grid ``SNAP``."""
    return round(round(v / SNAP) * SNAP, 6)


def _partition(
    rng: np.random.Generator, n: int, width: float, depth: float, min_dim: float
) -> list[Rect] | None:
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
            cut = snap(float(np.clip(rng.uniform(0.35, 0.65) * span, lo, hi)))
            cut = min(max(cut, snap(lo + SNAP / 2)), hi)
            if along_x:
                new = [(x0, y0, x0 + cut, y1), (x0 + cut, y0, x1, y1)]
            else:
                new = [(x0, y0, x1, y0 + cut), (x0, y0 + cut, x1, y1)]
            rects[i : i + 1] = new
            break
        else:
            return None
    return rects


def _assign_room_types(rng: np.random.Generator, rects: list[Rect]) -> list[str]:
    """Room types by size: the largest room is the living room, the smallest ones bathrooms, a long
    thin room (of six or more) the hallway."""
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


def _shared_walls(
    rects: list[Rect], min_len: float
) -> list[tuple[int, int, str, float, float, float]]:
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


def _place_doors(
    rng: np.random.Generator,
    rects: list[Rect],
    door_width: tuple[float, float],
    extra_door_prob: float,
) -> list[Door] | None:
    """A spanning tree of doors plus extras (see the module docstring), or None when the rooms
    cannot all be connected."""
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
        w = snap(rng.uniform(*door_width))
        w = float(np.clip(w, door_width[0], door_width[1]))
        m = WALL_THICKNESS / 2 + DOOR_END_MARGIN + w / 2
        c = snap(rng.uniform(lo + m, hi - m))
        c = float(np.clip(c, lo + m, hi - m))
        if axis == "y":
            doors.append(Door(x=coord, y=c, width=w, axis="y", rooms=(i, j)))
        else:
            doors.append(Door(x=c, y=coord, width=w, axis="x", rooms=(i, j)))
    return doors


def _wall_boxes(rects: list[Rect], doors: list[Door]) -> list[Rect]:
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

