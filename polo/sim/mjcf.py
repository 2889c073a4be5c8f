"""Instances, their geoms, and the MJCF text of a house.

Every instance (floor per room, wall pieces, receptacles, clutter, small objects) is an
:class:`polo.types.Instance` with its list of :class:`Geom`; :class:`HouseBuilder` collects them
and ``finish`` makes the :class:`polo.types.House` (obstacle footprints + MJCF). In the MJCF,
geom ``i{id}_g{k}`` belongs to instance ``id`` and each small object sits in its own body
``b{id}`` (so line-of-sight rays can exclude it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from polo.types import Door, House, Instance, Kind, Room, Surface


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
        robot_height: float,
    ) -> House:
        """The House: obstacles are the footprints of walls, receptacles and clutter that reach
        between 0.1 m and ``robot_height``."""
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


def box_geom(x0, y0, z0, x1, y1, z1, rgba=(0.5, 0.5, 0.5, 1.0)) -> Geom:
    """A box geom from its corners."""
    return Geom(
        "box",
        ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2),
        ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2),
        rgba,
    )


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
        # pose and field of view come from sim.camera: set on every render and when the GL
        # camera is made (polo.sim.cameras), so the MJCF restates neither
        '    <camera name="robot_camera"/>',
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
