"""``recorder=rerun``: one ``.rrd`` trajectory recording per episode.

This module and the three it logs with (:mod:`polo.viz.rerun_style`, :mod:`polo.viz.rerun_maps`,
:mod:`polo.viz.rerun_robot`) are the only ones of the project that write rerun recordings. Each
episode gets its own explicit ``rr.RecordingStream`` saved to
``<output_dir>/recordings/<episode_id>.rrd`` together with a default blueprint, so
``rerun <file>.rrd`` opens laid out. Time is the ``step`` sequence timeline (the episode's step
index). Entity paths are the constants of :mod:`polo.viz.paths`.

Failure policy: a failure to *log* one item (odd array from an agent, a rerun hiccup) must not end
an evaluation that is otherwise fine, but it must not pass unnoticed either. With ``strict=False``
(the default) the first failure of each item in an episode is logged as a warning with its
traceback, later ones are counted, and ``end_episode`` reports the counts at ERROR level (also in
``RerunRecorder.errors``). ``strict=True`` re-raises instead (tests use it). Failing to create the
recording file is a user-facing error (``PoloError`` naming the path) and always raises.
"""

from __future__ import annotations

import atexit
import logging
import weakref
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rerun as rr

from polo.errors import ConfigError, PoloError, check_range
from polo.types import (
    Action,
    AgentInfo,
    CameraSpec,
    EpisodeSpec,
    EpisodeTruth,
    House,
    Percept,
)
from polo.viz import episode_file, paths
from polo.viz.rerun_maps import MapLogging
from polo.viz.rerun_robot import RobotLogging
from polo.viz.rerun_style import APPLICATION_ID, STEP, default_blueprint

log = logging.getLogger(__name__)

_RESULT_KEYS = ("success", "spl", "e_d", "cp_d", "path_length", "steps", "collisions",
                "explored_area", "checked_area")


class RerunRecorder(MapLogging, RobotLogging):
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

    # -- end of episode ----------------------------------------------------------------------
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
