"""Expert demonstrations for the RL baseline (written by ``runner=demos``, read here).

One compressed file per (expert, episode): ``<dir>/<expert>/<episode_id>.npz`` holding the
observation the RL policy sees at every step (:func:`polo.rl.obs.build_observation`) and the
expert's action there:

============  =====================  =========================================================
key           dtype, shape           meaning
============  =====================  =========================================================
image         uint8 [T, C, H, W]     policy image in [0, 1], quantized: round(255 * v)
state         float32 [T, S]         policy state vector
action        int8 [T]               the expert's :class:`polo.types.Action` at that step
episode_id    str []                 episode
expert        str []                 expert name (the key of ``runner.agents``)
goal_category str []                 goal of the episode
success       bool []                the episode ended with a successful STOP
spl           float64 []             SPL of the episode
steps         int64 []               T
code_version  str []                 :func:`polo.provenance.code_version` of the writer
obs_spec      str []                 the :class:`polo.rl.obs.ObsSpec` as JSON
============  =====================  =========================================================

Files are zip archives with fixed member timestamps, so the same command writes byte-identical
files.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from polo.errors import DataFileError
from polo.results import atomic_path

ARRAY_KEYS = ("image", "state", "action")
META_KEYS = ("episode_id", "expert", "goal_category", "success", "spl", "steps", "code_version",
             "obs_spec")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def quantize(image: np.ndarray) -> np.ndarray:
    """float [0, 1] -> uint8 (round to the nearest of 256 levels)."""
    return np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)


def dequantize(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float32) / np.float32(255.0)


def write_demo(path: str | Path, *, image, state, action, **meta) -> int:
    """Write one episode (keys of the module table) atomically; return the file's bytes."""
    path = Path(path)
    data = {"image": quantize(np.asarray(image)),
            "state": np.asarray(state, dtype=np.float32),
            "action": np.asarray(action, dtype=np.int8)}
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        raise ValueError(f"write_demo: missing metadata {missing}")
    data.update({k: np.asarray(meta[k]) for k in META_KEYS})
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w",
                                                    compression=zipfile.ZIP_DEFLATED) as z:
        for k, v in data.items():  # like np.savez_compressed, minus the wall-clock timestamps
            buf = io.BytesIO()
            np.lib.format.write_array(buf, v, allow_pickle=False)
            info = zipfile.ZipInfo(f"{k}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, buf.getvalue())
    return path.stat().st_size


def read_demo(path: str | Path) -> dict:
    """One episode: ``image`` float32 [T, C, H, W] dequantized, ``state``, ``action``, metadata
    as Python scalars; DataFileError naming the file if it is missing or corrupt."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in (*ARRAY_KEYS, *META_KEYS)}
    except FileNotFoundError:
        raise DataFileError(f"{path}: demonstration file not found; make it with "
                            "python run.py runner=demos") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise DataFileError(f"{path}: corrupt demonstration file ({type(exc).__name__}); "
                            "delete it and re-run the same runner=demos command to regenerate "
                            "it") from None
    out = {"image": dequantize(d["image"]), "state": d["state"].astype(np.float32),
           "action": d["action"].astype(np.int64)}
    for k in META_KEYS:
        out[k] = d[k].item()
    out["obs_spec"] = json.loads(out["obs_spec"])
    if not (len(out["image"]) == len(out["state"]) == len(out["action"]) == out["steps"]):
        raise DataFileError(f"{path}: corrupt demonstration file (array lengths disagree)")
    return out


def demo_files(directory: str | Path) -> list[Path]:
    """Every ``<expert>/<episode>.npz`` under ``directory`` (a ``demos/`` dir), sorted."""
    return sorted(Path(directory).glob("*/*.npz"))


def load_demos(directory: str | Path, only_success: bool = True) -> list[dict]:
    """All episodes under ``directory`` (``<output_dir>/demos``), sorted by expert and episode;
    only the successful ones unless ``only_success=False``."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DataFileError(f"{directory}: no demonstrations directory; make it with "
                            "python run.py runner=demos")
    eps = [read_demo(f) for f in demo_files(directory)]
    return [e for e in eps if e["success"] or not only_success]
