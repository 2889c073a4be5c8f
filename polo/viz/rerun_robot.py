"""What a rerun recording shows of the robot: its body and camera, its poses and trajectory
(buffered and sent as columns), the camera images and detections, and the agent's goal, plan and
mode."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from polo.types import Action, AgentInfo
from polo.viz import paths
from polo.viz.rerun_style import GOAL_COLOR, PLAN_COLOR, ROBOT_COLOR, STEP, TRAJECTORY_COLOR


def _camera_rotation(tilt_deg: float) -> np.ndarray:
    """Columns: the camera's right / down / forward axes (OpenCV RDF) in the robot base frame
    (x forward, y left, z up), for a camera pitched by ``tilt_deg`` (negative = down)."""
    t = math.radians(tilt_deg)
    right = [0.0, -1.0, 0.0]
    down = [math.sin(t), 0.0, -math.cos(t)]
    forward = [math.cos(t), 0.0, math.sin(t)]
    return np.array([right, down, forward], dtype=np.float32).T


class RobotLogging:
    """The robot and camera part of :class:`polo.viz.rerun_recorder.RerunRecorder` (``_log``,
    the open recording and the settings are the recorder's)."""

    def _log_robot_body(self) -> None:
        h, r = self.robot_height, self.robot_radius
        self._log(paths.ROBOT_BASE, rr.Cylinders3D(
            lengths=[h], radii=[r], centers=[(0.0, 0.0, h / 2)], colors=ROBOT_COLOR,
            fill_mode="solid"), static=True)
        self._log(paths.ROBOT_BASE, rr.Arrows3D(
            vectors=[(2.2 * r, 0.0, 0.0)], origins=[(0.0, 0.0, h + 0.05)], colors=ROBOT_COLOR,
            radii=0.03), static=True)

    def _log_camera(self, height_px: int, width_px: int) -> None:
        self._log(paths.ROBOT_CAMERA, rr.Transform3D(
            translation=(0.0, 0.0, self.camera.mount_height),
            mat3x3=_camera_rotation(self.camera.tilt_deg)), static=True)
        fx = self.camera.fx * width_px / self.camera.width  # the logged image's own pixels
        self._log(paths.ROBOT_CAMERA, rr.Pinhole(
            focal_length=fx, width=width_px, height=height_px, image_plane_distance=0.4,
            color=ROBOT_COLOR), static=True)

    def _flush_columns(self) -> None:
        """Send the buffered poses and metrics, one ``send_columns`` call per entity."""
        poses, scalars = self._poses, self._scalars
        self._poses, self._scalars = [], {}
        if poses:
            a = np.asarray(poses, dtype=np.float64)
            half = a[:, 3] / 2.0
            zeros = np.zeros(len(a))
            self._rec.send_columns(
                paths.ROBOT_BASE,
                indexes=[rr.TimeColumn(STEP, sequence=a[:, 0].astype(np.int64))],
                columns=rr.Transform3D.columns(
                    translation=np.stack([a[:, 1], a[:, 2], zeros], axis=1),
                    quaternion=np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=1)),
                strict=True)
        for entity, (steps, values) in scalars.items():
            self._rec.send_columns(
                entity, indexes=[rr.TimeColumn(STEP, sequence=steps)],
                columns=rr.Scalars.columns(scalars=values), strict=True)

    def _log_pose(self, pose, collided: bool, action: Action) -> None:
        self._poses.append((self._step, float(pose.x), float(pose.y), float(pose.yaw)))
        xy = (float(pose.x), float(pose.y))
        # turns do not move the robot: the strip grows (and is re-logged) only when it moved
        if not self._trajectory or xy != self._trajectory[-1]:
            self._trajectory.append(xy)
            pts = np.asarray(self._trajectory, dtype=np.float32)
            strip = np.concatenate([pts, np.full((len(pts), 1), 0.03, np.float32)], axis=1)
            self._log(paths.TRAJECTORY, rr.LineStrips3D([strip], colors=TRAJECTORY_COLOR,
                                                        radii=0.025))
        if collided:
            self._log(paths.EVENTS, rr.TextLog("collision", level="WARN"))
        if action == Action.STOP:
            self._log(paths.EVENTS, rr.TextLog("STOP", level="INFO"))

    def _log_depth(self, depth: np.ndarray) -> None:
        d = np.asarray(depth, dtype=np.float32)
        # uint16 millimetres: half the bytes of float32, 1 mm resolution; 0 = no return
        mm = np.where(np.isfinite(d), d * 1000.0, 0.0)
        mm = np.clip(mm + 0.5, 0, 65535).astype(np.uint16)
        if not self._camera_logged and self.log_camera:
            self._log_camera(*mm.shape)
            self._camera_logged = True
        self._log(paths.CAMERA_DEPTH, rr.DepthImage(
            mm, meter=1000.0, colormap="turbo", depth_range=(0.0, self.camera.max_depth * 1000.0)))

    def _log_rgb(self, rgb: np.ndarray) -> None:
        img = rr.Image(np.asarray(rgb, dtype=np.uint8), color_model="RGB")
        if self.rgb_jpeg_quality is not None:
            img = img.compress(jpeg_quality=int(self.rgb_jpeg_quality))
        self._log(paths.CAMERA_RGB, img)

    def _log_detections(self, detection) -> None:
        for entity, s in ((paths.DETECTIONS_GOAL, detection.s_goal),
                          (paths.DETECTIONS_RECEPTACLE, detection.s_recp)):
            s = np.asarray(s, dtype=np.float32)
            # most frames detect nothing: an empty image repeats the last one logged, if empty
            empty = not s.any()
            if empty and self._empty_detection.get(entity) == s.shape:
                continue
            self._empty_detection[entity] = s.shape if empty else None
            u8 = np.clip(s, 0.0, 1.0) * 255.0 + 0.5
            self._log(entity, rr.Image(u8.astype(np.uint8), color_model="L"))

    def _log_agent(self, info: AgentInfo, step: int) -> None:
        if info.mode and info.mode != self._last_mode:
            self._log(paths.EVENTS, rr.TextLog(f"mode: {info.mode}", level="INFO"))
            self._last_mode = info.mode
        goal = None if info.goal_xy is None else (float(info.goal_xy[0]),
                                                  float(info.goal_xy[1]))
        if goal != self._last_goal:
            if goal is None:
                self._log(paths.GOAL, rr.Clear(recursive=False))
            else:
                self._log(paths.GOAL, rr.Points3D([(goal[0], goal[1], 0.1)], colors=GOAL_COLOR,
                                                  radii=0.15, labels=["goal"]))
            self._last_goal = goal
        path = None if info.path_xy is None else np.asarray(info.path_xy, dtype=np.float32)
        same = (path is None and self._last_path is None) or (
            path is not None and self._last_path is not None
            and path.shape == self._last_path.shape and np.array_equal(path, self._last_path))
        if not same:
            if path is None or len(path) == 0:
                self._log(paths.PLAN, rr.Clear(recursive=False))
            else:
                pts = np.concatenate([path.reshape(-1, 2),
                                      np.full((len(path), 1), 0.05, np.float32)], axis=1)
                self._log(paths.PLAN, rr.LineStrips3D([pts], colors=PLAN_COLOR, radii=0.03))
            self._last_path = path
        if (self.score_map_every and info.score_map is not None and info.score_grid is not None
                and step - self._last_score_step >= self.score_map_every):
            self._log_score_map(info.score_map, info.score_grid, step)
