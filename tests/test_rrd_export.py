"""``polo-export-rrd``: a recording becomes frames (GIF, PNGs, mp4) that show its episode."""

from __future__ import annotations

import builtins
import importlib.util
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from polo.errors import PoloError
from polo.testing import make
from polo.testing.episode import record_synthetic
from polo.viz import rrd_export
from polo.viz.rrd_export import PATH, ROBOT, FrameDrawer, export, main, read_recording


def _recording(tmp_path, n_steps=30):
    rec = make("recorder", ["recorder=rerun"], output_dir=str(tmp_path), strict=True)
    path, spec, steps = record_synthetic(rec, n_steps, n_voxels=500)
    return Path(path), spec, steps


def test_read_back_holds_the_poses_and_images(tmp_path):
    path, spec, steps = _recording(tmp_path)
    rec = read_recording(path)
    assert rec.episode_id == spec.episode_id
    assert rec.steps.tolist() == list(range(len(steps)))
    np.testing.assert_allclose(rec.xy, [[s[1].obs.pose.x, s[1].obs.pose.y] for s in steps],
                               atol=1e-5)
    np.testing.assert_allclose(np.cos(rec.yaw), [np.cos(s[1].obs.pose.yaw) for s in steps],
                               atol=1e-5)
    depth = rec.images[rrd_export.paths.CAMERA_DEPTH]
    assert [t for t, _ in depth] == list(range(len(steps)))
    first = np.asarray(steps[0][1].obs.depth)
    assert depth[0][1].shape == first.shape
    np.testing.assert_allclose(depth[0][1] / 1000.0, np.where(np.isfinite(first), first, 0.0),
                               atol=1e-3)
    assert rrd_export.paths.CAMERA_RGB in rec.images  # JPEG-compressed RGB decodes
    assert rec.images[rrd_export.paths.CAMERA_RGB][0][1].shape == (*first.shape, 3)
    assert {rrd_export.paths.HOUSE_FLOOR, rrd_export.paths.HOUSE_WALLS} <= set(rec.boxes)


def test_frames_draw_the_path_and_the_robot_where_it_was(tmp_path):
    path, _, steps = _recording(tmp_path)
    drawer = FrameDrawer(read_recording(path))
    last = len(steps) - 1
    frames = [drawer.frame(i) for i in range(len(steps))]
    assert len({f.shape for f in frames}) == 1  # one size for the whole video
    panel = drawer.map_panel(last, None)
    r, c = drawer.px[last]
    assert tuple(panel[r, c]) == ROBOT
    # the first poses are behind the robot now: the trail passes through them
    r0, c0 = drawer.px[0]
    if np.hypot(r - r0, c - c0) > 0.3 * drawer.scale:
        assert tuple(panel[r0, c0]) == PATH
    assert (panel == PATH).all(axis=-1).sum() >= len(np.unique(drawer.px[:last], axis=0)) // 2


@pytest.mark.parametrize("fmt", ["gif", "png"])
def test_export_writes_one_frame_per_kept_step(tmp_path, fmt):
    path, _, steps = _recording(tmp_path)
    out, n = export(path, tmp_path / ("video.gif" if fmt == "gif" else "frames"), every=7)
    assert n == len(range(0, len(steps), 7))
    if fmt == "gif":
        with Image.open(out) as im:
            assert im.n_frames == n
    else:
        assert sorted(p.name for p in out.iterdir()) == [
            f"frame_{s:05d}.png" for s in range(0, len(steps), 7)]


@pytest.mark.skipif(importlib.util.find_spec("av") is None, reason="PyAV not installed")
def test_mp4_export(tmp_path):
    import av

    path, _, steps = _recording(tmp_path)
    out, n = export(path, tmp_path / "video.mp4", start=5, end=24)
    assert n == 20
    with av.open(str(out)) as container:
        assert sum(1 for _ in container.decode(video=0)) == n


def test_mp4_without_pyav_is_one_line(tmp_path, monkeypatch, capsys):
    path, _, _ = _recording(tmp_path)
    real = builtins.__import__

    def no_av(name, *a, **k):
        if name == "av":
            raise ImportError("no av")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_av)
    assert main([str(path), "--out", str(tmp_path / "v.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "PyAV" in err
    assert not (tmp_path / "v.mp4").exists()


def test_bad_input_is_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.rrd"
    junk.write_bytes(b"not a recording at all")
    for argv, words in (([str(tmp_path / "missing.rrd")], "no such file"),
                        ([str(junk)], "not a readable rerun recording"),
                        ([str(junk), "--every", "0"], "every >= 1")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and words in err, err
    with pytest.raises(PoloError, match="format 'avi'"):
        export(junk, fmt="avi")


def test_several_recordings_into_one_dir(tmp_path, capsys):
    a, _, _ = _recording(tmp_path / "a", n_steps=12)
    b, _, _ = _recording(tmp_path / "b", n_steps=8)
    out = tmp_path / "out"
    assert main([str(a), str(b), "--out", str(out)]) == 2  # the same episode id twice
    assert "two recordings are named" in capsys.readouterr().err
    b2 = b.with_name("other.rrd")
    b.rename(b2)
    assert main([str(a), str(b2), "--out", str(out), "--format", "gif"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and "12 frames" in lines[0] and "8 frames" in lines[1]
    assert sorted(p.name for p in out.iterdir()) == sorted([a.stem + ".gif", "other.gif"])
