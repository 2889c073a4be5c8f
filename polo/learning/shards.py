"""On-disk format of POLoNet data pairs (written by ``runner=datagen``, read by ``runner=train``).

A split directory (``<data_dir>/<split>/``) holds compressed shards ``shard-JJJ-NNNNN.npz``
(``np.savez_compressed``; ``JJJ`` = datagen job shard, ``NNNNN`` = running number) and one index
per datagen job, ``index.json`` (single job) or ``index-JJJ-of-KKK.json``. A shard holds ``n``
pairs:

============  =====================  =========================================================
key           dtype, shape           meaning
============  =====================  =========================================================
inputs        float16 [n,15,S,S]     POLoNet input: -1 unobserved, else p(v) (0 free)
labels        float32 [n,2,S,S]      exact POLo exploration / exploitation sums (0 off-mask)
masks         bool [n,S,S]           labelled cells (navigable, mapped free, on the stride)
path_cost     float16 [n,S,S]        geodesic metres from the crop centre (inf unreachable)
house_seed    int64 [n]              house of the pair
step          int64 [n]              episode step of the snapshot
pose          float32 [n,3]          robot x, y, yaw at the snapshot (the crop centre)
episode_id    str [n]                episode of the pair
agent         str [n]                agent that drove the rollout
============  =====================  =========================================================
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from polo.errors import DataFileError
from polo.results import atomic_path

ARRAY_KEYS = ("inputs", "labels", "masks", "path_cost")
META_KEYS = ("house_seed", "step", "pose", "episode_id", "agent")


def write_shard(path: str | Path, pairs: list[dict]) -> int:
    """Stack ``pairs`` (dicts with the keys above, one pair each) into one compressed shard."""
    path = Path(path)
    data = {
        "inputs": np.stack([p["inputs"] for p in pairs]).astype(np.float16),
        "labels": np.stack([p["labels"] for p in pairs]).astype(np.float32),
        "masks": np.stack([p["masks"] for p in pairs]).astype(bool),
        "path_cost": np.stack([p["path_cost"] for p in pairs]).astype(np.float16),
        "house_seed": np.array([p["house_seed"] for p in pairs], dtype=np.int64),
        "step": np.array([p["step"] for p in pairs], dtype=np.int64),
        "pose": np.array([p["pose"] for p in pairs], dtype=np.float32).reshape(-1, 3),
        "episode_id": np.array([str(p["episode_id"]) for p in pairs]),
        "agent": np.array([str(p["agent"]) for p in pairs]),
    }
    with atomic_path(path, ".npz") as tmp:  # np.savez adds .npz to a name without it
        np.savez_compressed(tmp, **data)
    return len(pairs)


def read_shard(path: str | Path, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """Load a shard (all keys, or ``keys``); DataFileError naming the file if it is corrupt."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in (keys or z.files)}
    except FileNotFoundError:
        raise DataFileError(f"{path}: data shard not found; re-run runner=datagen") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise DataFileError(f"{path}: corrupt data shard ({type(exc).__name__}); delete it and "
                            "re-run the same runner=datagen command to regenerate it") from None


def index_files(split_dir: str | Path) -> list[Path]:
    return sorted(Path(split_dir).glob("index*.json"))


def read_label_config(split_dir: str | Path) -> dict:
    """What made a split's labels, from its index files: ``{"scorer": <the exact scorer's
    settings>, "protocol": <the search protocol>}`` (the index's ``labels``; for indexes written
    before it, the scorer node and protocol of the run config they hold; empty for data older
    still). DataFileError when the datagen jobs of one split disagree."""
    seen: dict[str, dict] = {}
    for f in index_files(Path(split_dir)):
        try:
            idx = json.loads(f.read_text())
            labels = idx.get("labels")
            if labels is None:
                cfg = idx.get("config") or {}
                scorer = (cfg.get("runner") or {}).get("scorer")
                labels = {k: v for k, v in (("scorer", scorer), ("protocol", cfg.get("protocol")))
                          if v is not None}
        except (ValueError, AttributeError):
            raise DataFileError(f"{f}: corrupt index; delete it and re-run "
                                "runner=datagen") from None
        seen[f.name] = labels
    kinds = {json.dumps(v, sort_keys=True) for v in seen.values()}
    if len(kinds) > 1:
        raise DataFileError(f"{split_dir}: its datagen jobs labelled with different scorers or "
                            f"protocols ({', '.join(sorted(seen))}); regenerate it with one "
                            "command")
    return next(iter(seen.values()), {})


def read_index(split_dir: str | Path) -> list[dict]:
    """All shard entries of a split directory (merged over datagen jobs), in file order."""
    split_dir = Path(split_dir)
    files = index_files(split_dir)
    if not files:
        raise DataFileError(f"{split_dir}: no index.json (no POLoNet data here); make it with "
                            "python run.py runner=datagen runner.output_dir=<data_dir>")
    shards = []
    for f in files:
        try:
            idx = json.loads(f.read_text())
            shards.extend(idx["shards"])
        except (ValueError, KeyError, TypeError):
            raise DataFileError(f"{f}: corrupt index; delete it and re-run "
                                "runner=datagen") from None
    return shards
