"""The robot cameras: depth (planar, metres) and instance ids per pixel.

Both follow :mod:`polo.geometry` (OpenCV frame, planar depth, pixel centres at +0.5, row 0 at the
top):

* :class:`GLCamera` (``sim.backend=egl``) renders depth and segmentation in one OpenGL pass
  (MuJoCo renderer internals, software GL through ``MUJOCO_GL=egl``), and RGB on request;
* :class:`RayCamera` (``sim.backend=raycast``) casts one ray per pixel with ``mj_multiRay`` (no
  GL).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from polo.errors import ConfigError, PoloError
from polo.geometry import camera_rotation, pixel_rays_camera
from polo.sim import BAD_MUJOCO_GL
from polo.sim.world import CompiledHouse
from polo.types import CameraSpec


def mujoco_cam_xmat(yaw: float, tilt_deg: float) -> np.ndarray:
    """MuJoCo camera frame (x right, y up, looks along -z) from the OpenCV one."""
    return (camera_rotation(yaw, tilt_deg) * np.array([1.0, -1.0, -1.0])[None, :]).ravel()


class GLCamera:
    """One OpenGL pass gives depth and segmentation (MuJoCo's id-colour mode); RGB on request."""

    def __init__(self, compiled: CompiledHouse, camera: CameraSpec, gl: object | None = None):
        if BAD_MUJOCO_GL is not None:
            raise ConfigError("MUJOCO_GL", f"unknown value {BAD_MUJOCO_GL!r} (use egl, osmesa "
                              "or glfw), so sim.backend=egl has no OpenGL; fix MUJOCO_GL or use "
                              "sim.backend=raycast")
        from mujoco import gl_context

        model = compiled.model
        self.w, self.h = camera.width, camera.height
        model.cam_fovy[0] = camera.vfov_deg  # the MJCF's robot_camera gets the spec's view
        model.vis.global_.offwidth = max(self.w, 1)
        model.vis.global_.offheight = max(self.h, 1)
        try:
            self.gl = gl if gl is not None else gl_context.GLContext(self.w, self.h)
            self.gl.make_current()
            self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except Exception as exc:  # noqa: BLE001 - GL failures come in many types
            raise PoloError(
                f"sim.backend=egl: OpenGL is not available ({type(exc).__name__}: {exc}); set "
                "MUJOCO_GL=egl before starting Python, or use sim.backend=raycast"
            ) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.mjr.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self.model, self.data = model, compiled.data
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 16)
        self.opt = mujoco.MjvOption()
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = 0
        self.rect = mujoco.MjrRect(0, 0, self.w, self.h)
        mujoco.mjv_updateScene(
            model, self.data, self.opt, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene
        )
        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
            mujoco.mjtRndFlag.mjRND_FOG,
        ):
            self.scene.flags[flag] = False
        # segid + 1 is what the id-colour pass writes; 0 = background
        self.seg_lut = np.full(self.scene.ngeom + 1, -1, dtype=np.int32)
        for i in range(self.scene.ngeom):
            g = self.scene.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                self.seg_lut[g.segid + 1] = compiled.geom_instance[g.objid]
        self._rgb = np.empty((self.h, self.w, 3), dtype=np.uint8)
        self._depth = np.empty((self.h, self.w), dtype=np.float32)
        near = np.float32(model.vis.map.znear * model.stat.extent)
        far = np.float32(model.vis.map.zfar * model.stat.extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        # reversed-Z depth buffer -> metric planar depth: z = d' / (buffer + c')
        self._c = float(np.float32(-0.5) * c - np.float32(0.5))
        self._d = float(np.float32(-0.5) * d)
        self.far = float(far)

    def _set_camera(self, pos: np.ndarray, xmat: np.ndarray) -> None:
        self.data.cam_xpos[0] = pos
        self.data.cam_xmat[0] = xmat
        mujoco.mjv_updateCamera(self.model, self.data, self.cam, self.scene)

    def depth_ids(self, pos: np.ndarray, xmat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.gl.make_current()
        self._set_camera(pos, xmat)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(self._rgb, self._depth, self.rect, self.mjr)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
        self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        rgb = self._rgb[::-1].astype(np.int32)  # GL rows start at the bottom
        segid = rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)
        ids = self.seg_lut[np.minimum(segid, len(self.seg_lut) - 1)]
        depth = (self._d / (self._depth[::-1].astype(np.float64) + self._c)).astype(np.float32)
        return depth, ids

    def rgb(self, pos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        self.gl.make_current()
        self._set_camera(pos, xmat)
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(self._rgb, None, self.rect, self.mjr)
        return self._rgb[::-1].copy()

    def close(self) -> None:
        if self.mjr is not None:
            self.gl.make_current()
            self.mjr.free()
            self.mjr = None


class RayCamera:
    """``mj_multiRay`` per pixel, split over threads (each with its own MjData)."""

    def __init__(
        self,
        compiled: CompiledHouse,
        camera: CameraSpec,
        threads: int,
        pool: ThreadPoolExecutor | None,
    ):
        self.compiled = compiled
        self.rays_cam = pixel_rays_camera(camera).reshape(-1, 3)
        self.height, self.width = camera.height, camera.width
        self.n = len(self.rays_cam)
        self.threads = max(1, min(threads, self.n))
        self.datas = [compiled.data]
        for _ in range(self.threads - 1):
            d = mujoco.MjData(compiled.model)
            mujoco.mj_forward(compiled.model, d)
            self.datas.append(d)
        self.pool = pool
        self.bounds = np.linspace(0, self.n, self.threads + 1).astype(int)
        self.gid = np.empty(self.n, dtype=np.int32)
        self.dist = np.empty(self.n, dtype=np.float64)
        self.cutoff = float(camera.max_depth * np.linalg.norm(self.rays_cam, axis=1).max()) + 0.1

    def _cast(self, k: int, origin: np.ndarray, vec: np.ndarray) -> None:
        a, b = self.bounds[k], self.bounds[k + 1]
        gid, dist = self.gid[a:b], self.dist[a:b]
        mujoco.mj_multiRay(
            self.compiled.model,
            self.datas[k],
            origin,
            vec[a:b].ravel(),
            None,
            1,
            -1,
            gid,
            dist,
            None,
            b - a,
            self.cutoff,
        )

    def depth_ids(self, origin: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vec = np.ascontiguousarray(self.rays_cam @ rot.T)
        if self.threads == 1 or self.pool is None:
            self._cast(0, origin, vec)
        else:
            list(self.pool.map(lambda k: self._cast(k, origin, vec), range(self.threads)))
        # unit-z rays: the ray parameter is the planar depth
        depth = np.where(self.gid >= 0, self.dist, np.inf).astype(np.float32)
        ids = np.where(self.gid >= 0, self.compiled.geom_instance[np.maximum(self.gid, 0)], -1)
        shape = (self.height, self.width)
        return depth.reshape(shape), ids.astype(np.int32).reshape(shape)
