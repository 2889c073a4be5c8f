"""The look of a rerun recording: its application id and timeline, the colours, the colour map
of probabilities and scores, and the layout (blueprint) a recording opens with."""

from __future__ import annotations

import colorsys
import zlib

import numpy as np
import rerun.blueprint as rrb

from polo.viz import paths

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
