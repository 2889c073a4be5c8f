"""Small objects: target objects resting exactly on receptacle surfaces.

Each surface of a receptacle receives a Poisson number of objects (mean ``OBJECT_RATE`` of its
category, else ``OBJECT_DENSITY`` per m^2 of surface, at most 3; at most 4 a surface and
``max_objects`` a receptacle), whose categories are drawn from the object/receptacle prior times
the object/room factor; an object fits under the next shelf level and keeps 3 cm from the others
on its surface.
"""

from __future__ import annotations

import numpy as np

from polo.sim.catalogue import (
    CATEGORY_RGBA,
    OBJECT_CATEGORIES,
    OBJECT_DENSITY,
    OBJECT_IN_ROOM,
    OBJECT_ON_RECEPTACLE,
    OBJECT_RATE,
    OBJECT_SPECS,
)
from polo.sim.mjcf import Geom, HouseBuilder
from polo.types import Kind


def place_objects(
    rng: np.random.Generator,
    b: HouseBuilder,
    recp_id: int,
    room: int,
    room_type: str,
    max_objects: int,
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
