"""Camera geometry shared by the simulator (ray casting), the mapper and the metrics.

One definition of the camera so that what is sensed and what is mapped agree exactly.
"""

from __future__ import annotations

import math

import numpy as np

from polo.types import CameraSpec, Pose


def camera_rotation(yaw: float, tilt_deg: float) -> np.ndarray:
    """World-from-camera rotation (columns: camera x right, y down, z forward in world coords).

    ``down = forward x right`` is written out (the same products and differences as
    ``np.cross``, so the same bits) and the last pose's matrix is reused: the simulator, the
    mapper and the metrics all ask for it once per step."""
    key = (yaw, tilt_deg)
    last = _LAST_ROTATION[0]  # one (key, matrix) tuple: a thread reads a consistent pair
    if last is not None and last[0] == key:
        return last[1].copy()
    t = math.radians(tilt_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    ct, st = math.cos(t), math.sin(t)
    fx, fy, fz = c * ct, s * ct, st
    rx, ry = s, -c
    # forward x right with right = (rx, ry, 0)
    down = (fy * 0.0 - fz * ry, fz * rx - fx * 0.0, fx * ry - fy * rx)
    rot = np.array([[rx, down[0], fx], [ry, down[1], fy], [0.0, down[2], fz]])
    _LAST_ROTATION[0] = (key, rot)
    return rot.copy()


_LAST_ROTATION: list = [None]


def camera_position(pose: Pose, camera: CameraSpec) -> np.ndarray:
    return np.array([pose.x, pose.y, camera.mount_height])


def pixel_rays_camera(camera: CameraSpec) -> np.ndarray:
    """Per-pixel ray directions in the camera frame with unit z: shape [H, W, 3].

    Pixel (v, u) looks through its centre (u + 0.5, v + 0.5). Planar depth d at a pixel is the
    point ``d * ray``.
    """
    u = (np.arange(camera.width) + 0.5 - camera.cx) / camera.fx
    v = (np.arange(camera.height) + 0.5 - camera.cy) / camera.fy
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv, np.ones_like(uu)], axis=-1)


def pixel_rays_world(pose: Pose, camera: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """Camera origin (3,) and per-pixel world ray directions [H, W, 3] (unit planar-z scale)."""
    rot = camera_rotation(pose.yaw, camera.tilt_deg)
    rays = pixel_rays_camera(camera) @ rot.T
    return camera_position(pose, camera), rays


def depth_to_points(depth: np.ndarray, pose: Pose, camera: CameraSpec) -> np.ndarray:
    """Back-project planar depth [H, W] to world points [H, W, 3] (inf depth -> inf points)."""
    origin, rays = pixel_rays_world(pose, camera)
    return origin + rays * depth[..., None]
