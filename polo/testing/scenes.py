"""Analytic scenes for tests and benchmarks of perception and mapping: axis-aligned boxes on a
floor plane, ray cast with NumPy through ``polo.geometry`` (no simulator needed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from polo.geometry import pixel_rays_world
from polo.types import CameraSpec, Observation, Pose


@dataclass
class BoxScene:
    """Boxes ``(xmin, ymin, zmin, xmax, ymax, zmax)`` with instance ids; floor z = 0 has
    ``floor_id`` (None = no floor)."""

    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    floor_id: int | None = 0

    def add(self, lo, hi, instance_id: int) -> BoxScene:
        self.boxes = np.vstack([self.boxes, np.r_[lo, hi][None]])
        self.ids = np.r_[self.ids, instance_id].astype(np.int32)
        return self

    def cast(self, origin: np.ndarray, rays: np.ndarray, max_t: float):
        """Planar depth (t along rays with unit camera z) and instance ids of the first hit."""
        shape = rays.shape[:-1]
        r = rays.reshape(-1, 3)
        best = np.full(r.shape[0], np.inf)
        ids = np.full(r.shape[0], -1, np.int32)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / r
            if self.floor_id is not None:
                tf = -origin[2] * inv[:, 2]
                ok = (tf > 0) & (r[:, 2] < 0)
                best = np.where(ok, tf, best)
                ids[ok] = self.floor_id
            if len(self.boxes):
                lo = (self.boxes[None, :, :3] - origin) * inv[:, None, :]
                hi = (self.boxes[None, :, 3:] - origin) * inv[:, None, :]
                tmin = np.nanmax(np.minimum(lo, hi), axis=2)
                tmax = np.nanmin(np.maximum(lo, hi), axis=2)
                ok = (tmax >= tmin) & (tmax > 0)
                t = np.where(ok, np.maximum(tmin, 0.0), np.inf)
                j = np.argmin(t, axis=1)
                tb = t[np.arange(r.shape[0]), j]
                closer = tb < best
                best = np.where(closer, tb, best)
                ids[closer] = self.ids[j[closer]]
        far = best > max_t
        best[far] = np.inf
        ids[far] = -1
        return best.reshape(shape).astype(np.float32), ids.reshape(shape)

    def render(self, pose: Pose, camera: CameraSpec, step: int = 0) -> Observation:
        origin, rays = pixel_rays_world(pose, camera)
        depth, ids = self.cast(origin, rays, camera.max_depth)
        return Observation(depth=depth, instance_ids=ids, pose=pose, step=step)


def room_scene(size: float = 6.0, wall_height: float = 2.5, seed: int = 0) -> BoxScene:
    """A square room centred on the origin: four walls (ids 1-4), a table (id 10, top at
    0.75 m), a counter (id 11), a couch (id 12), a few boxes (ids 20+) and a cup on the table
    (id 30)."""
    rng = np.random.default_rng(seed)
    h = size / 2.0
    s = BoxScene()
    t = 0.1
    s.add((-h - t, -h - t, 0), (h + t, -h, wall_height), 1)
    s.add((-h - t, h, 0), (h + t, h + t, wall_height), 2)
    s.add((-h - t, -h, 0), (-h, h, wall_height), 3)
    s.add((h, -h, 0), (h + t, h, wall_height), 4)
    s.add((1.0, 0.5, 0.0), (2.0, 1.3, 0.75), 10)  # table
    s.add((-h + 0.05, -1.5, 0.0), (-h + 0.65, 1.5, 0.9), 11)  # counter
    s.add((-1.0, h - 1.0, 0.0), (1.0, h - 0.1, 0.45), 12)  # couch
    for k in range(5):
        c = rng.uniform(-h + 0.8, h - 0.8, 2)
        e = rng.uniform(0.2, 0.5, 3)
        s.add(
            (c[0] - e[0] / 2, c[1] - e[1] / 2, 0.0),
            (c[0] + e[0] / 2, c[1] + e[1] / 2, e[2]),
            20 + k,
        )
    s.add((1.45, 0.85, 0.75), (1.54, 0.94, 0.85), 30)  # cup (9 cm) on the table
    return s
