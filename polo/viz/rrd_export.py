"""Frames out of a ``.rrd`` recording: an mp4, an animated GIF or a PNG sequence, no viewer needed.

``polo-export-rrd <run dir>/recordings/<episode_id>.rrd`` (or ``python -m polo.viz.rrd_export``)
reads a recording of :class:`polo.viz.rerun_recorder.RerunRecorder` back and draws one frame per
step: the house from above (rooms, walls, furniture, the goal instances and the success region,
as the recording holds them) with the path driven so far, the robot and its current exploration
goal; beside it the camera images the recording holds at that step (depth, RGB, the detector's
goal scores), each the latest logged at or before the step. A caption names the episode, the
step and the agent's mode.

Formats: ``gif`` (Pillow, always available), ``png`` (a directory of ``frame_NNNNN.png``) and
``mp4`` (PyAV: ``pip install av``, or the ``video`` extra). ``--every N`` keeps every N-th step.
Bad input (a missing file, a file that is not a recording, a recording without robot poses, an
unknown format) ends in one line and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from polo.errors import PoloError
from polo.viz import paths

FORMATS = ("gif", "png", "mp4")
PANEL_HEIGHT = 320  # px of every panel of a frame
CAPTION_HEIGHT = 22
MAP_MAX_WIDTH = 560
BACKGROUND = (250, 250, 250)
WALL = (50, 50, 50)
PATH = (30, 120, 255)
ROBOT = (20, 20, 20)
HEADING = (255, 200, 0)
GOAL = (255, 0, 200)
SUCCESS_REGION = (120, 220, 120)
TARGET = (230, 30, 30)
# rerun's channel datatypes (rerun.encodings.ChannelDatatype) as NumPy dtypes
_DTYPES = {6: np.uint8, 7: np.int8, 8: np.uint16, 9: np.int16, 10: np.uint32, 11: np.int32,
           12: np.uint64, 13: np.int64, 33: np.float16, 34: np.float32, 35: np.float64}
_CHANNELS = {1: 1, 2: 3, 3: 4, 4: 3, 5: 4, None: 1}  # colour model -> channels
IMAGE_ENTITIES = (paths.CAMERA_DEPTH, paths.CAMERA_RGB, paths.DETECTIONS_GOAL)


@dataclass
class Recording:
    """What the frames are drawn from: static house boxes, poses and images by step."""

    episode_id: str
    steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # entity -> (N, 4) [xmin, ymin, xmax, ymax] and (N, 3) uint8 colours
    boxes: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    region: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    images: dict[str, list[tuple[int, np.ndarray]]] = field(default_factory=dict)
    goals: list[tuple[int, tuple[float, float] | None]] = field(default_factory=list)
    modes: list[tuple[int, str]] = field(default_factory=list)
    depth_max: float = 10.0


def _unpack_colors(packed, n: int, default=(180, 180, 180)) -> np.ndarray:
    """rerun's packed 0xRRGGBBAA colours -> (n, 3) uint8 (one colour repeats for all)."""
    if not packed:
        return np.tile(np.array(default, np.uint8), (n, 1))
    c = np.asarray(packed, dtype=np.uint64)
    rgb = np.stack([(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255], axis=1).astype(np.uint8)
    return np.tile(rgb, (n, 1)) if len(rgb) == 1 and n > 1 else rgb[:n]


def _image(buffer: np.ndarray, fmt: dict) -> np.ndarray:
    dtype = _DTYPES.get(fmt.get("channel_datatype"))
    if dtype is None:
        raise PoloError(f"unsupported image channel type {fmt.get('channel_datatype')}")
    ch = _CHANNELS.get(fmt.get("color_model"), 1)
    a = np.frombuffer(buffer.tobytes(), dtype=dtype)
    shape = (fmt["height"], fmt["width"]) + ((ch,) if ch > 1 else ())
    return a.reshape(shape)


def _rows(rb, name: str):
    """Per-row list-valued cells of a component column as a list (None for empty rows)."""
    return rb.column(name).to_pylist()


def _buffers(rb, name: str) -> list[np.ndarray]:
    """The byte buffers of an image column, one per row, without Python lists of ints."""
    inner = rb.column(name).flatten()  # one list<uint8> per row (each row holds one buffer)
    values = inner.flatten().to_numpy(zero_copy_only=False)
    offsets = np.asarray(inner.offsets)
    offsets = offsets - offsets[0]  # flatten() starts at the first row's buffer
    return [values[offsets[i]:offsets[i + 1]] for i in range(len(inner))]


def read_recording(path: str | Path) -> Recording:
    """Read what the frames need out of ``path`` (a recording of ``RerunRecorder``)."""
    import rerun.chunk as rrc

    path = Path(path)
    if not path.is_file():
        raise PoloError(f"recording {path}: no such file")
    try:
        reader = rrc.RrdReader(str(path))
        stores = reader.recordings()
        chunks = list(reader.stream().to_chunks())
    except Exception as exc:  # noqa: BLE001  (rerun raises its own types for a bad file)
        raise PoloError(f"recording {path}: not a readable rerun recording "
                        f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
                        ) from None
    rec = Recording(episode_id=stores[0].recording_id if stores else path.stem)
    poses: dict[int, tuple] = {}
    quats: dict[int, tuple] = {}
    for chunk in chunks:
        entity = chunk.entity_path.lstrip("/")
        rb = chunk.to_record_batch()
        names = set(rb.schema.names)
        if chunk.is_static:
            if "Boxes3D:half_sizes" in names and entity.startswith(paths.HOUSE):
                centers = np.asarray(_rows(rb, "Boxes3D:centers")[0], float).reshape(-1, 3)
                half = np.asarray(_rows(rb, "Boxes3D:half_sizes")[0], float).reshape(-1, 3)
                colors = (_rows(rb, "Boxes3D:colors")[0] if "Boxes3D:colors" in names else None)
                rec.boxes[entity] = (np.concatenate([centers[:, :2] - half[:, :2],
                                                     centers[:, :2] + half[:, :2]], axis=1),
                                     _unpack_colors(colors, len(centers)))
            if entity == paths.HOUSE_SUCCESS_REGION and "Points3D:positions" in names:
                rec.region = np.asarray(_rows(rb, "Points3D:positions")[0], float)[:, :2]
            continue
        if "step" not in names:
            continue
        steps = rb.column("step").to_pylist()
        if entity == paths.ROBOT_BASE and "Transform3D:translation" in names:
            for s, t in zip(steps, _rows(rb, "Transform3D:translation"), strict=True):
                if t:
                    poses[s] = t[0]
            if "Transform3D:quaternion" in names:
                for s, q in zip(steps, _rows(rb, "Transform3D:quaternion"), strict=True):
                    if q:
                        quats[s] = q[0]
        elif entity in IMAGE_ENTITIES:
            kind = "DepthImage" if entity == paths.CAMERA_DEPTH else "Image"
            if f"{kind}:buffer" in names:
                fmts = _rows(rb, f"{kind}:format")
                for s, buf, fmt in zip(steps, _buffers(rb, f"{kind}:buffer"), fmts, strict=True):
                    rec.images.setdefault(entity, []).append((s, _image(buf, fmt[0])))
                if kind == "DepthImage" and "DepthImage:depth_range" in names:
                    rng, meter = _rows(rb, "DepthImage:depth_range")[0], \
                        _rows(rb, "DepthImage:meter")[0]
                    if rng and meter:
                        rec.depth_max = float(rng[0][1]) / float(meter[0])
            elif "EncodedImage:blob" in names:
                for s, blob in zip(steps, _buffers(rb, "EncodedImage:blob"), strict=True):
                    rec.images.setdefault(entity, []).append((s, _decode(blob)))
        elif entity == paths.GOAL:
            if "Points3D:positions" in names:
                for s, p in zip(steps, _rows(rb, "Points3D:positions"), strict=True):
                    rec.goals.append((s, (p[0][0], p[0][1]) if p else None))
            elif "Clear:is_recursive" in names:
                rec.goals += [(s, None) for s in steps]
        elif entity == paths.EVENTS and "TextLog:text" in names:
            for s, text in zip(steps, _rows(rb, "TextLog:text"), strict=True):
                if text and text[0].startswith("mode: "):
                    rec.modes.append((s, text[0][6:]))
    if not poses:
        raise PoloError(f"recording {path}: holds no robot poses ({paths.ROBOT_BASE}); "
                        "is it a POLo episode recording?")
    rec.steps = np.array(sorted(poses), dtype=np.int64)
    rec.xy = np.array([poses[s][:2] for s in rec.steps], float)
    q = np.array([quats.get(s, (0.0, 0.0, 0.0, 1.0)) for s in rec.steps], float)
    rec.yaw = 2.0 * np.arctan2(q[:, 2], q[:, 3])
    for seq in rec.images.values():
        seq.sort(key=lambda r: r[0])
    rec.goals.sort(key=lambda r: r[0])
    rec.modes.sort(key=lambda r: r[0])
    return rec


def _decode(blob: np.ndarray) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(blob.tobytes())).convert("RGB"))


def _latest(seq: list[tuple[int, object]], step: int, start: int = 0) -> tuple[object, int]:
    """The value of ``seq`` (sorted by step) logged at or before ``step``, and the index to
    resume from (frames go forward, so each sequence is walked once)."""
    i, value = start, None
    while i < len(seq) and seq[i][0] <= step:
        i += 1
    if i:
        value = seq[i - 1][1]
    return value, max(i - 1, 0)


class FrameDrawer:
    """Draws the frames of one recording (NumPy rasters; Pillow only for the caption)."""

    def __init__(self, rec: Recording):
        self.rec = rec
        boxes = [b for b, _ in rec.boxes.values()]
        pts = [rec.xy, *(np.concatenate([b[:, :2], b[:, 2:]]) for b in boxes)]
        allpts = np.concatenate([p for p in pts if len(p)])
        self.lo = allpts.min(axis=0) - 0.3
        extent = np.maximum(allpts.max(axis=0) + 0.3 - self.lo, 1e-3)
        self.scale = min(PANEL_HEIGHT / extent[1], MAP_MAX_WIDTH / extent[0])  # px per m
        self.size = (PANEL_HEIGHT, int(np.ceil(extent[0] * self.scale)))
        self.base = self._static_map()
        self.trail = np.zeros(self.size, bool)
        px = self._px(rec.xy)
        self.px = px
        self._drawn = 0
        self._cursor: dict[str, int] = {}
        import matplotlib

        self.turbo = (matplotlib.colormaps["turbo"](np.linspace(0, 1, 256))[:, :3] * 255
                      ).astype(np.uint8)

    def _px(self, xy: np.ndarray) -> np.ndarray:
        """world (x, y) -> integer (row, col) of the map panel (y up)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        col = (xy[:, 0] - self.lo[0]) * self.scale
        row = self.size[0] - 1 - (xy[:, 1] - self.lo[1]) * self.scale
        return np.stack([row, col], axis=1).round().astype(int)

    def _fill(self, img: np.ndarray, box: np.ndarray, color) -> None:
        (r1, c0), (r0, c1) = self._px(box[:2])[0], self._px(box[2:])[0]
        r0, c0 = max(r0, 0), max(c0, 0)
        img[r0:max(r1 + 1, r0 + 1), c0:max(c1 + 1, c0 + 1)] = color

    def _static_map(self) -> np.ndarray:
        img = np.empty((*self.size, 3), np.uint8)
        img[:] = BACKGROUND
        order = (paths.HOUSE_FLOOR, paths.HOUSE_RECEPTACLES, paths.HOUSE_CLUTTER,
                 paths.HOUSE_WALLS, paths.HOUSE_GOAL_INSTANCES)
        for entity in order:
            if entity not in self.rec.boxes:
                continue
            b, colors = self.rec.boxes[entity]
            for box, color in zip(b, colors, strict=True):  # tens of boxes, not voxels
                if entity == paths.HOUSE_FLOOR:
                    color = (0.5 * color + 0.5 * 255).astype(np.uint8)  # rooms pale
                elif entity == paths.HOUSE_WALLS:
                    color = WALL
                elif entity == paths.HOUSE_GOAL_INSTANCES:
                    color = TARGET
                self._fill(img, box, color)
        if len(self.rec.region):
            rc = self._clip(self._px(self.rec.region))
            img[rc[:, 0], rc[:, 1]] = SUCCESS_REGION
        return img

    def _clip(self, rc: np.ndarray) -> np.ndarray:
        return np.clip(rc, 0, np.array(self.size) - 1)

    def _segment(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        n = int(np.abs(b - a).max()) + 1
        t = np.linspace(0.0, 1.0, n)[:, None]
        return self._clip((a + (b - a) * t).round().astype(int))

    def _disc(self, img, center, radius, color) -> None:
        r = int(max(radius, 1))
        dr, dc = np.mgrid[-r:r + 1, -r:r + 1]
        keep = dr ** 2 + dc ** 2 <= r * r
        rc = self._clip(np.stack([center[0] + dr[keep], center[1] + dc[keep]], axis=1))
        img[rc[:, 0], rc[:, 1]] = color

    def map_panel(self, i: int, goal) -> np.ndarray:
        while self._drawn < i:  # the trail grows by the segments walked since the last frame
            seg = self._segment(self.px[self._drawn], self.px[self._drawn + 1])
            self.trail[seg[:, 0], seg[:, 1]] = True
            self._drawn += 1
        img = self.base.copy()
        img[self.trail] = PATH
        if goal is not None:
            g = self._px(np.array(goal))[0]
            self._disc(img, g, 0.12 * self.scale, GOAL)
        here = self.px[i]
        tip = self._px(self.rec.xy[i] + 0.35 * np.array([np.cos(self.rec.yaw[i]),
                                                          np.sin(self.rec.yaw[i])]))[0]
        seg = self._segment(here, tip)
        img[seg[:, 0], seg[:, 1]] = HEADING
        self._disc(img, here, 0.18 * self.scale, ROBOT)  # the heading sticks out in front
        return img

    def _camera_panel(self, entity: str, img: np.ndarray) -> np.ndarray:
        if entity == paths.CAMERA_DEPTH:
            d = img.astype(np.float32) / 1000.0
            idx = np.clip(d / self.rec.depth_max * 255.0, 0, 255).astype(np.uint8)
            rgb = self.turbo[idx]
            rgb[img == 0] = 0
        elif img.ndim == 2:  # detector scores: black to magenta
            s = img.astype(np.float32) / 255.0
            rgb = (np.stack([s, 0.2 * s, s], axis=-1) * 255).astype(np.uint8)
        else:
            rgb = img[..., :3].astype(np.uint8)
        k = max(PANEL_HEIGHT // rgb.shape[0], 1)  # nearest-neighbour upscale
        rgb = np.repeat(np.repeat(rgb, k, axis=0), k, axis=1)
        out = np.zeros((PANEL_HEIGHT, rgb.shape[1], 3), np.uint8)
        out[:min(PANEL_HEIGHT, rgb.shape[0])] = rgb[:PANEL_HEIGHT]
        return out

    def frame(self, i: int) -> np.ndarray:
        step = int(self.rec.steps[i])
        goal, self._cursor["goal"] = _latest(self.rec.goals, step, self._cursor.get("goal", 0))
        mode, self._cursor["mode"] = _latest(self.rec.modes, step, self._cursor.get("mode", 0))
        panels = [self.map_panel(i, goal)]
        for entity in IMAGE_ENTITIES:
            seq = self.rec.images.get(entity)
            if not seq:
                continue
            img, self._cursor[entity] = _latest(seq, step, self._cursor.get(entity, 0))
            if img is None:
                img = np.zeros_like(seq[0][1])
            panels.append(self._camera_panel(entity, img))
        body = np.concatenate([p for pair in zip(panels, [_gap()] * len(panels), strict=True)
                               for p in pair][:-1], axis=1)
        caption = f"{self.rec.episode_id}   step {step}" + (f"   {mode}" if mode else "")
        return _with_caption(body, caption)


def _gap() -> np.ndarray:
    return np.full((PANEL_HEIGHT, 4, 3), 255, np.uint8)


def _with_caption(body: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    strip = Image.new("RGB", (body.shape[1], CAPTION_HEIGHT), (255, 255, 255))
    ImageDraw.Draw(strip).text((6, 5), text, fill=(0, 0, 0))
    out = np.concatenate([np.asarray(strip), body], axis=0)
    pad = (-out.shape[0]) % 2, (-out.shape[1]) % 2  # even sides: what mp4's yuv420p needs
    return np.pad(out, ((0, pad[0]), (0, pad[1]), (0, 0)), constant_values=255)


def export(path: str | Path, out: str | Path | None = None, *, fmt: str | None = None,
           every: int = 1, fps: float = 10.0, start: int = 0, end: int | None = None,
           progress: bool = False) -> tuple[Path, int]:
    """Write the frames of the recording ``path``; returns (what was written, frames).

    ``out`` defaults to ``<recording without .rrd>.<fmt>`` (a ``_frames`` dir for png); ``fmt``
    defaults to the suffix of ``out``, else ``gif``."""
    if fmt is None:
        suffix = Path(out).suffix.lstrip(".").lower() if out is not None else ""
        fmt = suffix if suffix in FORMATS else ("png" if out is not None else "gif")
    if fmt not in FORMATS:
        raise PoloError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")
    if every < 1 or fps <= 0 or start < 0 or (end is not None and end < start):
        raise PoloError(f"--every {every} / --fps {fps} / --start {start} / --end {end}: "
                        "every >= 1, fps > 0 and 0 <= start <= end")
    if fmt == "mp4":
        try:
            import av
        except ImportError:
            raise PoloError("mp4 export needs PyAV: pip install av (or use --format gif or "
                            "png)") from None
    rec = read_recording(path)
    path = Path(path)
    if out is None:
        out = path.with_name(path.stem + ("_frames" if fmt == "png" else f".{fmt}"))
    out = Path(out)
    last = rec.steps[-1] if end is None else end
    keep = np.flatnonzero((rec.steps >= start) & (rec.steps <= last))
    keep = keep[::every]
    if not len(keep):
        raise PoloError(f"recording {path}: no step in [{start}, {end}] (it has steps "
                        f"{rec.steps[0]}-{rec.steps[-1]})")
    drawer = FrameDrawer(rec)
    frames = (drawer.frame(int(i)) for i in keep)
    if progress:
        from tqdm import tqdm

        frames = tqdm(frames, total=len(keep), desc=f"export {rec.episode_id}", unit="frame")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    if fmt == "png":
        from PIL import Image

        out.mkdir(exist_ok=True)
        for i, frame in zip(keep, frames, strict=True):
            Image.fromarray(frame).save(out / f"frame_{int(rec.steps[i]):05d}.png")
    elif fmt == "gif":
        from PIL import Image

        images = [Image.fromarray(f).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
                  for f in frames]
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(round(1000.0 / fps)), loop=0)
        tmp.replace(out)
    else:
        from fractions import Fraction

        with av.open(str(tmp), mode="w", format="mp4") as container:
            stream = None
            for frame in frames:
                if stream is None:
                    codec = "libx264" if "libx264" in av.codecs_available else "mpeg4"
                    stream = container.add_stream(codec, rate=Fraction(fps).limit_denominator())
                    stream.width, stream.height = frame.shape[1], frame.shape[0]
                    stream.pix_fmt = "yuv420p"
                for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
                    container.mux(packet)
            for packet in stream.encode():
                container.mux(packet)
        tmp.replace(out)
    return out, len(keep)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="polo-export-rrd", description="Draw the frames of POLo .rrd recordings into an "
        "mp4, a GIF or PNGs: the house from above with the path, beside the camera images.")
    parser.add_argument("recordings", nargs="+", help="one or more .rrd files")
    parser.add_argument("--out", help="output file (.gif/.mp4) or PNG dir; with several "
                        "recordings a directory that gets <episode_id>.<format> each "
                        "(default: beside each recording)")
    parser.add_argument("--format", choices=FORMATS, help="default: --out's suffix, else gif")
    parser.add_argument("--every", type=int, default=1, help="keep every N-th step (1)")
    parser.add_argument("--fps", type=float, default=10.0, help="frames per second (10)")
    parser.add_argument("--start", type=int, default=0, help="first step")
    parser.add_argument("--end", type=int, default=None, help="last step")
    args = parser.parse_args(argv)
    try:
        stems = [Path(r).stem for r in args.recordings]
        if args.out is not None and len(set(stems)) < len(stems):
            dup = next(s for s in stems if stems.count(s) > 1)
            raise PoloError(f"two recordings are named {dup}.rrd: one --out dir cannot hold "
                            "both; export them one at a time")
        for rrd in args.recordings:
            out = args.out
            if out is not None and len(args.recordings) > 1:
                fmt = args.format or "gif"
                out = Path(out) / (Path(rrd).stem + ("" if fmt == "png" else f".{fmt}"))
            written, n = export(rrd, out, fmt=args.format, every=args.every, fps=args.fps,
                                start=args.start, end=args.end, progress=sys.stderr.isatty())
            print(f"{rrd}: {n} frames -> {written}")
    except PoloError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
