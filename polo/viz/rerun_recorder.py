"""``recorder=rerun``: one ``.rrd`` trajectory recording per episode.

This is the only module of the project that calls rerun. Each episode gets its own explicit
``rr.RecordingStream`` saved to ``<output_dir>/recordings/<episode_id>.rrd`` together with a
default blueprint, so ``rerun <file>.rrd`` opens laid out. Time is the ``step`` sequence timeline
(the episode's step index). Entity paths are the constants of :mod:`polo.viz.paths`.

Failure policy: a failure to *log* one item (odd array from an agent, a rerun hiccup) must not end
an evaluation that is otherwise fine, but it must not pass unnoticed either. With ``strict=False``
(the default) the first failure of each item in an episode is logged as a warning with its
traceback, later ones are counted, and ``end_episode`` reports the counts at ERROR level (also in
``RerunRecorder.errors``). ``strict=True`` re-raises instead (tests use it). Failing to create the
recording file is a user-facing error (``PoloError`` naming the path) and always raises.
"""

from __future__ import annotations

import atexit
import colorsys
import logging
import math
import weakref
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from polo.errors import ConfigError, PoloError, check_range
from polo.types import (
    Action,
    AgentInfo,
    CameraSpec,
    EpisodeSpec,
    EpisodeTruth,
    House,
    Kind,
    Percept,
)
from polo.viz import episode_file, paths

log = logging.getLogger(__name__)

APPLICATION_ID = "polo"
STEP = "step"  # the timeline

WALL_COLOR = (150, 150, 150, 255)
CLUTTER_COLOR = (120, 105, 90, 255)
GOAL_COLOR = (255, 0, 200, 255)
SUCCESS_COLOR = (0, 230, 120, 255)
PROMISING_COLOR = (255, 200, 0, 255)
ROBOT_COLOR = (30, 120, 255, 255)
TRAJECTORY_COLOR = (30, 120, 255, 255)
PLAN_COLOR = (255, 120, 0, 255)

# anchor colours of the probability / score colour map (dark blue -> cyan -> yellow -> red),
# interpolated linearly; low values stay visible on a dark or light background
_CMAP_ANCHORS = np.array(
    [[40, 30, 120], [20, 150, 220], [120, 220, 90], [250, 220, 30], [230, 40, 20]],
    dtype=np.float32,
)

_RESULT_KEYS = ("success", "spl", "e_d", "cp_d", "path_length", "steps", "collisions",
                "explored_area", "checked_area")


def colormap(values: np.ndarray, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """Map values to uint8 RGB (N, 3) with the recording's colour map; ``lo``/``hi`` bound it."""
    v = np.asarray(values, dtype=np.float32)
    span = hi - lo if hi > lo else 1.0
    t = np.clip((v - lo) / span, 0.0, 1.0) * (len(_CMAP_ANCHORS) - 1)
    i = np.minimum(t.astype(np.int64), len(_CMAP_ANCHORS) - 2)
    f = (t - i)[..., None]
    rgb = _CMAP_ANCHORS[i] * (1.0 - f) + _CMAP_ANCHORS[i + 1] * f
    return rgb.astype(np.uint8)


# the same map as 256 packed 0xRRGGBBAA entries: colouring 20k voxels is one indexing operation
_LUT = colormap(np.linspace(0.0, 1.0, 256)).astype(np.uint32)
_LUT_PACKED = (_LUT[:, 0] << 24) | (_LUT[:, 1] << 16) | (_LUT[:, 2] << 8) | np.uint32(255)


def packed_colors(values: np.ndarray, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """:func:`colormap` quantised to 256 levels, as packed RGBA uint32 (what rerun stores)."""
    span = hi - lo if hi > lo else 1.0
    t = (np.asarray(values, dtype=np.float32) - np.float32(lo)) * np.float32(255.0 / span)
    idx = np.clip(t + 0.5, 0, 255).astype(np.uint8)
    return _LUT_PACKED[idx]


def category_color(category: str, saturation: float = 0.55, value: float = 0.85) -> tuple:
    """A stable colour per category name (same category, same colour, in every recording)."""
    hue = (zlib.crc32(category.encode()) % 360) / 360.0
    r, g, b = colorsys.hsv_to_rgb(hue, saturation, value)
    return (int(r * 255), int(g * 255), int(b * 255), 255)


def default_blueprint(
    *, rgb: bool = True, depth: bool = True, detections: bool = True,
    eye: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None,
) -> rrb.Blueprint:
    """The layout a recording opens with: the 3D world on the left; camera images, metrics and
    the episode's event log / summary on the right. ``eye`` = (position, look_target)."""
    eye_controls = None
    if eye is not None:
        eye_controls = rrb.EyeControls3D(position=eye[0], look_target=eye[1], eye_up=(0, 0, 1))
    world = rrb.Spatial3DView(origin=paths.WORLD, name="world", eye_controls=eye_controls)
    images = []
    if rgb:
        images.append(rrb.Spatial2DView(origin=paths.CAMERA_RGB, name="rgb"))
    if depth:
        images.append(rrb.Spatial2DView(origin=paths.CAMERA_DEPTH, name="depth"))
    if detections:
        images.append(rrb.Spatial2DView(origin=paths.DETECTIONS_GOAL, name="s_goal"))
        images.append(rrb.Spatial2DView(origin=paths.DETECTIONS_RECEPTACLE, name="s_recp"))
    right = []
    if images:
        right.append(rrb.Horizontal(*images))
    right.append(rrb.Tabs(
        rrb.TimeSeriesView(origin=paths.METRICS, name="metrics"),
        rrb.TimeSeriesView(origin=paths.RESULT, name="result"),
        rrb.TextLogView(origin=paths.EVENTS, name="events"),
        rrb.TextDocumentView(origin=paths.SUMMARY, name="summary"),
    ))
    shares = [1.0, 1.2] if images else [1.0]
    return rrb.Blueprint(
        rrb.Horizontal(world, rrb.Vertical(*right, row_shares=shares), column_shares=[3, 2]),
        collapse_panels=True,
    )


def _camera_rotation(tilt_deg: float) -> np.ndarray:
    """Columns: the camera's right / down / forward axes (OpenCV RDF) in the robot base frame
    (x forward, y left, z up), for a camera pitched by ``tilt_deg`` (negative = down)."""
    t = math.radians(tilt_deg)
    right = [0.0, -1.0, 0.0]
    down = [math.sin(t), 0.0, -math.cos(t)]
    forward = [math.cos(t), 0.0, math.sin(t)]
    return np.array([right, down, forward], dtype=np.float32).T


class RerunRecorder:
    """Writes one rerun recording per episode (implements :class:`polo.types.Recorder`).

    Args:
        output_dir: the run directory; recordings go to ``<output_dir>/recordings/<id>.rrd``.
        episodes: record at most this many episodes of the run (None = every episode); later
            episodes run unrecorded and ``end_episode`` returns None for them.
        image_every: log the camera images (depth, RGB, detections) every N steps.
        log_depth: log the depth image (uint16 millimetres, 0 = no return).
        log_rgb: log the RGB image when the observation carries one.
        rgb_jpeg_quality: JPEG-compress RGB at this quality (None = lossless raw pixels).
        log_detections: log the detector's per-pixel goal / receptacle scores as images.
        voxels_every: log the mapper's occupied voxels every N steps (0 = never); needs a map
            with ``occupied_voxels(max_points)`` returning world xyz (N, 3) and p (N,).
        max_voxels: at most this many voxels per snapshot (passed to the mapper).
        voxel_size: drawn size of a voxel, metres (the mapper's ``voxel_size`` when it has one).
        score_map_every: log the agent's score map at most every N steps, and only when it
            changed (0 = never).
        max_score_points: subsample the score map to at most this many floor points.
        log_camera: draw the camera frustum on the robot.
        camera: the robot's camera (the simulator's ``CameraSpec``): its mount height, tilt and
            focal length place the drawn frustum, its depth range sets the depth colour map.
        robot_radius, robot_height: size of the drawn robot body.
        flush_every: robot poses and per-step metrics are buffered and sent as columns every
            N steps (and when the episode ends): one call per N steps instead of one per step.
        strict: re-raise logging failures instead of warning and counting them.
    """

    def __init__(
        self,
        *,
        output_dir: str,
        episodes: int | None,
        image_every: int,
        log_depth: bool,
        log_rgb: bool,
        rgb_jpeg_quality: int | None,
        log_detections: bool,
        voxels_every: int,
        max_voxels: int,
        voxel_size: float,
        score_map_every: int,
        max_score_points: int,
        log_camera: bool,
        camera: CameraSpec,
        robot_radius: float,
        robot_height: float,
        flush_every: int,
        strict: bool,
    ):
        if episodes is not None:
            check_range("recorder.episodes", episodes, 0)
        check_range("recorder.image_every", image_every, 1)
        check_range("recorder.voxels_every", voxels_every, 0)
        check_range("recorder.max_voxels", max_voxels, 1)
        check_range("recorder.voxel_size", voxel_size, 0, lo_open=True)
        check_range("recorder.score_map_every", score_map_every, 0)
        check_range("recorder.max_score_points", max_score_points, 1)
        if not isinstance(camera, CameraSpec):
            raise ConfigError("recorder.camera", f"expected the simulator's CameraSpec "
                              f"(recorder.camera: ${{sim.camera}}), got {type(camera).__name__}")
        check_range("recorder.robot_radius", robot_radius, 0, lo_open=True)
        check_range("recorder.robot_height", robot_height, 0, lo_open=True)
        check_range("recorder.flush_every", flush_every, 1)
        if rgb_jpeg_quality is not None:
            check_range("recorder.rgb_jpeg_quality", rgb_jpeg_quality, 1, 100)
        self.output_dir = Path(output_dir)
        self.episodes = episodes
        self.image_every = int(image_every)
        self.log_depth, self.log_rgb, self.log_detections = log_depth, log_rgb, log_detections
        self.rgb_jpeg_quality = rgb_jpeg_quality
        self.voxels_every, self.max_voxels = int(voxels_every), int(max_voxels)
        self.voxel_size = float(voxel_size)
        self.score_map_every, self.max_score_points = int(score_map_every), int(max_score_points)
        self.log_camera = log_camera
        self.camera = camera
        self.robot_radius, self.robot_height = robot_radius, robot_height
        self.flush_every = int(flush_every)
        self.strict = strict

        self.errors: dict[str, int] = {}  # item -> failures in the current episode
        self._rec: rr.RecordingStream | None = None
        self._path: Path | None = None
        self._recorded = 0
        self._reset_episode_state()
        # a run that dies mid-episode still gets the buffered steps and a closed file
        atexit.register(_close_at_exit, weakref.ref(self))

    # -- lifecycle ---------------------------------------------------------------------------
    @property
    def recordings_dir(self) -> Path:
        return self.output_dir / "recordings"

    def recording_path(self, episode_id: str) -> Path:
        return episode_file(self.recordings_dir, episode_id, ".rrd")

    def _reset_episode_state(self) -> None:
        self.errors = {}
        self._step = -1
        self._trajectory: list[tuple[float, float]] = []
        self._camera_logged = False
        self._last_goal: tuple[float, float] | None = None
        self._last_path: np.ndarray | None = None
        self._last_score: tuple[np.ndarray, object] | None = None
        self._last_score_step = -(10**9)
        self._last_mode = ""
        self._empty_detection: dict[str, tuple | None] = {}
        self._poses: list[tuple[int, float, float, float]] = []  # buffered (step, x, y, yaw)
        self._scalars: dict[str, tuple[list[int], list[float]]] = {}  # entity -> steps, values

    def start_episode(self, episode: EpisodeSpec, house: House, truth: EpisodeTruth) -> None:
        if self._rec is not None:  # the previous episode never ended (it raised): close it
            self._close()
        self._reset_episode_state()
        if self.episodes is not None and self._recorded >= self.episodes:
            return
        path = self.recording_path(episode.episode_id)
        try:
            self.recordings_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise PoloError(f"{self.recordings_dir}: cannot create the recordings folder "
                            f"({exc.strerror})") from exc
        rec = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=episode.episode_id)
        xmin, ymin, xmax, ymax = house.bounds
        cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
        extent = max(xmax - xmin, ymax - ymin, 1.0)
        eye = ((cx, cy - 0.55 * extent, 0.95 * extent), (cx, cy, 0.0))
        blueprint = default_blueprint(rgb=self.log_rgb, depth=self.log_depth,
                                      detections=self.log_detections, eye=eye)
        try:
            rec.save(path, default_blueprint=blueprint)
        except Exception as exc:  # rerun raises its own error types for I/O
            raise PoloError(f"{path}: cannot write the recording ({exc})") from exc
        self._rec, self._path = rec, path
        self._recorded += 1
        self._episode = episode
        rec.send_recording_name(episode.episode_id)
        self._guard("house", self._log_house, house, truth, episode)
        self._guard("robot", self._log_robot_body)

    def log_step(
        self,
        step: int,
        percept: Percept,
        action: Action,
        info: AgentInfo | None,
        metrics: dict[str, float],
    ) -> None:
        rec = self._rec
        if rec is None:
            return
        self._step = step
        rec.set_time(STEP, sequence=step)
        obs = percept.obs
        self._guard("pose", self._log_pose, obs.pose, obs.collided, action)
        if step % self.image_every == 0:
            if self.log_depth:
                self._guard("depth", self._log_depth, obs.depth)
            if self.log_rgb and obs.rgb is not None:
                self._guard("rgb", self._log_rgb, obs.rgb)
            if self.log_detections and percept.detection is not None:
                self._guard("detections", self._log_detections, percept.detection)
        if (self.voxels_every and step % self.voxels_every == 0 and percept.maps is not None
                and hasattr(percept.maps, "occupied_voxels")):
            self._guard("voxels", self._log_voxels, percept.maps)
        if info is not None:
            self._guard("agent", self._log_agent, info, step)
        for key, value in metrics.items():
            if _is_number(value):
                steps, values = self._scalars.setdefault(paths.metric(key), ([], []))
                steps.append(step)
                values.append(float(value))
        if len(self._poses) >= self.flush_every:
            self._guard("columns", self._flush_columns)

    def end_episode(self, result: dict) -> str | None:
        rec, path = self._rec, self._path
        if rec is None or path is None:
            return None
        try:
            last = max(self._step, 0)
            rec.set_time(STEP, sequence=last)
            final = {k: result[k] for k in _RESULT_KEYS if _is_number(result.get(k))}
            self._guard("result", self._log_scalars, paths.result, final)
            self._guard("summary", self._log_summary, result)
        finally:
            self._close()
        if self.errors:
            log.error("recording %s: logging failures %s (first of each logged above)", path,
                      self.errors)
        return str(path)

    def close(self) -> None:
        """Flush and close the open recording, if any (also done by the next start_episode)."""
        self._close()

    def _close(self) -> None:
        if self._rec is not None:
            self._guard("columns", self._flush_columns)
        rec, self._rec = self._rec, None
        if rec is not None:
            rec.flush()
            rec.disconnect()

    # -- failure policy ----------------------------------------------------------------------
    def _guard(self, item: str, fn: Callable, *args) -> None:
        try:
            fn(*args)
        except Exception:
            if self.strict:
                raise
            n = self.errors.get(item, 0)
            self.errors[item] = n + 1
            if n == 0:
                log.warning("recording %s: failed to log %s at step %d (further failures of "
                            "it are counted)", self._path, item, self._step, exc_info=True)

    def _log(self, entity: str, data, *, static: bool = False) -> None:
        # strict=True: rerun raises on bad data instead of only printing; _guard decides
        self._rec.log(entity, data, static=static, strict=True)

    # -- static content ----------------------------------------------------------------------
    def _log_house(self, house: House, truth: EpisodeTruth, episode: EpisodeSpec) -> None:
        by_kind: dict[Kind, list] = {k: [] for k in Kind}
        for inst in house.instances.values():
            by_kind[Kind(inst.kind)].append(inst)
        if house.rooms:
            mins = [(r.xmin, r.ymin, -0.02) for r in house.rooms]
            sizes = [(r.xmax - r.xmin, r.ymax - r.ymin, 0.02) for r in house.rooms]
            colors = [category_color(r.room_type, 0.25, 0.95) for r in house.rooms]
            labels = [r.room_type for r in house.rooms]
            self._log(paths.HOUSE_FLOOR, rr.Boxes3D(mins=mins, sizes=sizes, colors=colors,
                                                     labels=labels, fill_mode="solid",
                                                     show_labels=False), static=True)
        elif by_kind[Kind.FLOOR]:
            self._log_instances(paths.HOUSE_FLOOR, by_kind[Kind.FLOOR], (220, 220, 220, 255),
                                labels=False)
        self._log_instances(paths.HOUSE_WALLS, by_kind[Kind.WALL], WALL_COLOR, labels=False)
        self._log_instances(paths.HOUSE_RECEPTACLES, by_kind[Kind.RECEPTACLE], None, labels=True)
        self._log_instances(paths.HOUSE_CLUTTER, by_kind[Kind.CLUTTER], CLUTTER_COLOR,
                            labels=False)
        goal_ids = set(truth.goal_instance_ids) | set(episode.goal_instance_ids)
        objects = [i for i in by_kind[Kind.OBJECT] if i.instance_id not in goal_ids]
        self._log_instances(paths.HOUSE_OBJECTS, objects, None, labels=True, bright=True)
        goals = [house.instances[i] for i in sorted(goal_ids) if i in house.instances]
        if goals:
            mn = np.array([g.aabb_min for g in goals]) - 0.05
            mx = np.array([g.aabb_max for g in goals]) + 0.05
            self._log(paths.HOUSE_GOAL_INSTANCES, rr.Boxes3D(
                mins=mn, sizes=mx - mn, colors=GOAL_COLOR, radii=0.015,
                labels=[f"goal: {g.category}" for g in goals], show_labels=True), static=True)
        if truth.success_region is not None and truth.success_region.any():
            iy, ix = np.nonzero(truth.success_region)
            stride = max(1, len(iy) // 20_000)
            x, y = truth.grid.cell_to_world(iy[::stride], ix[::stride])
            xyz = np.stack([x, y, np.full_like(x, 0.01)], axis=1).astype(np.float32)
            self._log(paths.HOUSE_SUCCESS_REGION, rr.Points3D(
                xyz, colors=(*SUCCESS_COLOR[:3], 110), radii=truth.grid.resolution / 2),
                static=True)
        if truth.promising_surfaces:
            s = truth.promising_surfaces
            self._log(paths.HOUSE_PROMISING, rr.Boxes3D(
                mins=[(p.xmin, p.ymin, p.z) for p in s],
                sizes=[(p.xmax - p.xmin, p.ymax - p.ymin, 0.005) for p in s],
                colors=PROMISING_COLOR, radii=0.01), static=True)

    def _log_instances(self, entity: str, instances: list, color, *, labels: bool,
                       bright: bool = False) -> None:
        if not instances:
            return
        mn = np.array([i.aabb_min for i in instances], dtype=np.float32)
        mx = np.array([i.aabb_max for i in instances], dtype=np.float32)
        if color is None:
            sat, val = (0.9, 1.0) if bright else (0.45, 0.8)
            colors = [category_color(i.category, sat, val) for i in instances]
        else:
            colors = color
        self._log(entity, rr.Boxes3D(
            mins=mn, sizes=mx - mn, colors=colors, fill_mode="solid",
            labels=[i.category for i in instances] if labels else None,
            show_labels=bool(labels and bright)), static=True)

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

    # -- per step ----------------------------------------------------------------------------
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

    def _log_voxels(self, maps) -> None:
        xyz, p = maps.occupied_voxels(max_points=self.max_voxels)
        xyz = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
        p = np.asarray(p, dtype=np.float32).reshape(-1)
        if len(xyz) != len(p):
            raise ValueError(f"occupied_voxels returned {len(xyz)} positions, {len(p)} "
                             "probabilities")
        size = float(getattr(maps, "voxel_size", self.voxel_size))
        self._log(paths.MAP_VOXELS, rr.Points3D(xyz, colors=packed_colors(p), radii=size / 2))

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

    def _log_score_map(self, score: np.ndarray, grid, step: int) -> None:
        score = np.asarray(score, dtype=np.float32)
        if score.shape != grid.shape:
            raise ValueError(f"score_map shape {score.shape} != score_grid shape {grid.shape}")
        last = self._last_score
        if last is not None and last[1] == grid and np.array_equal(last[0], score,
                                                                   equal_nan=True):
            return  # unchanged since it was last logged
        self._last_score, self._last_score_step = (score.copy(), grid), step
        valid = np.isfinite(score)
        iy, ix = np.nonzero(valid)
        if len(iy) == 0:
            self._log(paths.MAP_SCORE, rr.Clear(recursive=False))
            return
        stride = max(1, math.ceil(len(iy) / self.max_score_points))
        iy, ix = iy[::stride], ix[::stride]
        vals = score[iy, ix]
        x, y = grid.cell_to_world(iy, ix)
        xyz = np.stack([x, y, np.full_like(x, 0.02)], axis=1).astype(np.float32)
        lo, hi = float(vals.min()), float(vals.max())
        self._log(paths.MAP_SCORE, rr.Points3D(xyz, colors=packed_colors(vals, lo, hi),
                                               radii=grid.resolution * math.sqrt(stride) / 2))

    def _log_scalars(self, path_of: Callable[[str], str], values: dict) -> None:
        for key, value in values.items():
            if _is_number(value):
                self._log(path_of(key), rr.Scalars(float(value)))

    def _log_summary(self, result: dict) -> None:
        rows = [f"| {k} | {_fmt(v)} |" for k, v in result.items()
                if isinstance(v, (int, float, str, bool))]
        title = f"# Episode {result.get('episode_id', '')}\n\n"
        text = title + "| metric | value |\n| --- | --- |\n" + "\n".join(rows)
        self._log(paths.SUMMARY, rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN),
                  static=True)


def _close_at_exit(ref: weakref.ref) -> None:
    recorder = ref()
    if recorder is not None:
        recorder.close()


def _is_number(v) -> bool:
    """bool, int or float (Python or NumPy): what becomes a Scalars entry."""
    return isinstance(v, (bool, int, float, np.integer, np.floating, np.bool_))


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
