"""What houses are made of: room types, receptacle / clutter / small-object categories with their
size ranges, the room recipes, the object co-occurrence priors and the colours.

These tables are the design of the procedural houses, not run parameters (those are
:class:`polo.sim.house.HouseParams`); every value here has this module as its one owner.
Lengths are metres.
"""

from __future__ import annotations

WALL_HEIGHT = 2.5
WALL_THICKNESS = 0.1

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

# Floor colour per room type.
FLOOR_RGBA: dict[str, tuple[float, float, float, float]] = {
    "kitchen": (0.82, 0.80, 0.74, 1),
    "living_room": (0.70, 0.56, 0.40, 1),
    "bedroom": (0.66, 0.52, 0.38, 1),
    "bathroom": (0.80, 0.84, 0.86, 1),
    "dining_room": (0.68, 0.54, 0.38, 1),
    "office": (0.60, 0.55, 0.50, 1),
    "hallway": (0.74, 0.66, 0.55, 1),
}


def floor_rgba(room_type: str) -> tuple[float, float, float, float]:
    """The floor colour of a room type (the generic floor colour for unknown types)."""
    return FLOOR_RGBA.get(room_type, CATEGORY_RGBA["floor"])
