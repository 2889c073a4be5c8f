"""Lightning DataModule over the datagen shards (format: :mod:`polo.learning.shards`).

``setup()`` (never ``__init__``) decompresses each split's shards once into uncompressed ``.npy``
caches next to them (``<split>/cache/<index fingerprint>/``) and memory-maps those, so random
access is cheap and RAM holds only the batches in flight (paper scale, 20k pairs, is ~22 GB of
inputs). A changed index gets a new cache directory; concurrent jobs share it safely.

Label normalisation: the network is trained on ``label / label_scale`` per channel, where
``label_scale[c]`` is the ``scale_quantile`` quantile (default 0.995) of channel ``c``'s labelled
values in the *training* split, so normalised labels lie mostly in [0, 1] (like the paper's). The
scale is stored in the checkpoint; :class:`~polo.learning.scorer.PoloNetScorer` multiplies it back.
MAE values reported by training and evaluation are in these normalised units.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from polo.errors import ConfigError, DataFileError, check_range
from polo.learning.augment import augment_pair
from polo.learning.shards import read_index, read_label_config, read_shard

log = logging.getLogger(__name__)

CACHE_KEYS = {"inputs": np.float16, "labels": np.float32, "masks": np.bool_,
              "path_cost": np.float16}


def open_split(split_dir: str | Path, cache_dir: str | Path | None = None
               ) -> dict[str, np.ndarray]:
    """Memory-mapped arrays of all pairs of a split (building the cache if needed), plus the
    small per-pair metadata (house_seed, step, episode_id, agent) in RAM."""
    split_dir = Path(split_dir)
    shards = read_index(split_dir)
    if not shards:
        raise DataFileError(f"{split_dir}: index lists no shards; re-run runner=datagen")
    fingerprint = hashlib.sha1(json.dumps(
        [(s["file"], s["pairs"]) for s in shards]).encode()).hexdigest()[:16]
    # one immutable directory per index state: concurrent jobs never rewrite files another job
    # has memory-mapped; each builds privately and the first rename wins
    root = Path(cache_dir) if cache_dir is not None else split_dir / "cache"
    cache = root / fingerprint
    total = int(sum(s["pairs"] for s in shards))
    if not (cache / "cache.json").exists():
        final, cache = cache, root / f"{fingerprint}.tmp-{os.getpid()}"
        cache.mkdir(parents=True, exist_ok=True)
        first = read_shard(split_dir / shards[0]["file"], ("inputs",))["inputs"]
        shapes = {"inputs": (total, *first.shape[1:]),
                  "labels": (total, 2, *first.shape[2:]),
                  "masks": (total, *first.shape[2:]),
                  "path_cost": (total, *first.shape[2:])}
        mm = {k: np.lib.format.open_memmap(cache / f"{k}.npy", mode="w+", dtype=dt,
                                           shape=shapes[k]) for k, dt in CACHE_KEYS.items()}
        meta: dict[str, list] = {"house_seed": [], "step": [], "episode_id": [], "agent": []}
        at = 0
        for s in shards:
            d = read_shard(split_dir / s["file"])
            n = len(d["inputs"])
            if n != s["pairs"]:
                raise DataFileError(f"{split_dir / s['file']}: holds {n} pairs, index says "
                                    f"{s['pairs']}; delete it and re-run runner=datagen")
            for k in CACHE_KEYS:
                mm[k][at:at + n] = d[k]
            for k in meta:
                meta[k].extend(d[k].tolist())
            at += n
        for a in mm.values():
            a.flush()
        del mm
        (cache / "meta.json").write_text(json.dumps(meta))
        (cache / "cache.json").write_text(json.dumps({"fingerprint": fingerprint,
                                                      "pairs": total}))
        try:
            os.rename(cache, final)
            cache = final
        except OSError:  # another job finished first: use its copy, drop ours
            shutil.rmtree(cache, ignore_errors=True)
            cache = final
    out: dict = {k: np.load(cache / f"{k}.npy", mmap_mode="r") for k in CACHE_KEYS}
    out.update({k: np.asarray(v) for k, v in json.loads((cache / "meta.json").read_text()).items()})
    return out


def compute_label_scale(labels: np.ndarray, masks: np.ndarray, indices: np.ndarray,
                        quantile: float = 0.995, max_pairs: int = 512) -> list[float]:
    """Per-channel ``quantile`` of labelled values over pairs ``indices`` (an evenly spaced
    subset of at most ``max_pairs`` of them)."""
    indices = np.asarray(indices)
    idx = indices[np.linspace(0, len(indices) - 1, min(len(indices), max_pairs)).astype(int)]
    scales = []
    for c in range(labels.shape[1]):
        vals = np.concatenate([labels[i, c][masks[i]] for i in idx])
        q = float(np.quantile(vals, quantile)) if vals.size else 0.0
        if not q > 0:
            q = float(vals.max()) if vals.size and vals.max() > 0 else 1.0
        scales.append(q)
    return scales


def subset_by_episode(episode_ids: np.ndarray, indices: np.ndarray, n: int) -> np.ndarray:
    """The first ``n`` of ``indices``, taking whole episodes in a fixed pseudo-random order (by a
    hash of the episode id), so subsets are nested and their pairs are not split across
    episodes."""
    indices = np.asarray(indices)
    eps = episode_ids[indices]
    uniq = sorted(set(eps.tolist()), key=lambda e: hashlib.sha1(str(e).encode()).hexdigest())
    rank = {e: i for i, e in enumerate(uniq)}
    order = indices[np.argsort([rank[e] for e in eps], kind="stable")]
    return np.sort(order[:n])


class PolonetPairs(Dataset):
    """Pairs of one split: ``(input [15,S,S], normalised label [2,S,S], mask [S,S],
    path cost [S,S])`` (path cost in metres from the crop centre, inf where unreachable; it
    feeds the decision loss and the validation regret, not the network)."""

    def __init__(self, arrays: dict[str, np.ndarray], indices: np.ndarray,
                 label_scale: list[float], *, augment: bool = False, max_shift: int = 8,
                 rotations: bool = True):
        self.arrays, self.indices = arrays, np.asarray(indices)
        self.scale = np.asarray(label_scale, dtype=np.float32).reshape(-1, 1, 1)
        self.augment, self.max_shift, self.rotations = augment, max_shift, rotations

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, i: int):
        j = int(self.indices[i])
        pair = {"input": np.asarray(self.arrays["inputs"][j], dtype=np.float32),
                "label": np.asarray(self.arrays["labels"][j], dtype=np.float32) / self.scale,
                "mask": np.array(self.arrays["masks"][j]),
                "path_cost": np.asarray(self.arrays["path_cost"][j], dtype=np.float32)}
        if self.augment:
            # torch's generator is seeded per worker by Lightning/PyTorch -> reproducible runs
            rng = np.random.default_rng(int(torch.randint(0, 2**62, (1,)).item()))
            pair = augment_pair(pair, rng, max_shift=self.max_shift, rotations=self.rotations)
        return (torch.from_numpy(pair["input"]), torch.from_numpy(pair["label"]),
                torch.from_numpy(pair["mask"]), torch.from_numpy(pair["path_cost"]))


class PoloNetDataModule(L.LightningDataModule):
    """Train / val / test pairs from ``data_dir/{train,val,test}`` (datagen's layout).

    Args:
        data_dir: the datagen output directory.
        batch_size, num_workers: DataLoader settings.
        augment: random dihedral transform + translation of training pairs (False = ablation).
        max_shift: largest random translation, cells.
        val_fraction: used only when ``data_dir/val`` is missing: hold out this fraction of the
            training *houses* for validation.
        label_scale: fixed per-channel label scale (None: computed from the training split).
        scale_quantile: quantile used for the automatic label scale.
        cache_dir: where the uncompressed caches go (None: ``<split dir>/cache``).
        train_pairs: train on this many pairs only (None: all): whole *episodes* drawn in a
            fixed seeded order, so a smaller set is a subset of every larger one (for the
            data-scaling curve).
    """

    def __init__(self, *, data_dir: str, batch_size: int, num_workers: int, augment: bool,
                 max_shift: int, val_fraction: float, label_scale: list[float] | None,
                 scale_quantile: float, cache_dir: str | None, train_pairs: int | None,
                 seed: int):
        super().__init__()
        check_range("data.batch_size", batch_size, 1)
        check_range("data.num_workers", num_workers, 0)
        check_range("data.max_shift", max_shift, 0, 95)
        check_range("data.val_fraction", val_fraction, 0, 1, hi_open=True)
        check_range("data.scale_quantile", scale_quantile, 0, 1, lo_open=True)
        if label_scale is not None and (len(label_scale) != 2 or min(label_scale) <= 0):
            raise ConfigError("data.label_scale", f"expected two positive numbers, got "
                                                  f"{label_scale!r}")
        self.data_dir = Path(data_dir)
        self.batch_size, self.num_workers = int(batch_size), int(num_workers)
        self.augment, self.max_shift = bool(augment), int(max_shift)
        self.val_fraction, self.scale_quantile = float(val_fraction), float(scale_quantile)
        self.fixed_scale = list(label_scale) if label_scale is not None else None
        self.cache_dir = cache_dir
        if train_pairs is not None:
            check_range("data.train_pairs", train_pairs, 1)
        self.train_pairs = None if train_pairs is None else int(train_pairs)
        self.seed = seed
        self.label_scale: list[float] | None = None
        self.label_config: dict = {}  # the exact scorer and protocol of the labels (train split)
        self.splits: dict[str, PolonetPairs] = {}

    def _cache(self, split: str) -> str | None:
        return None if self.cache_dir is None else str(Path(self.cache_dir) / split)

    def setup(self, stage: str | None = None) -> None:
        if self.splits and stage != "test":
            return
        if stage in (None, "fit", "validate"):
            if not (self.data_dir / "train").is_dir():
                raise DataFileError(f"{self.data_dir / 'train'}: no training pairs; make them "
                                    "with python run.py runner=datagen")
            train = open_split(self.data_dir / "train", self._cache("train"))
            self.label_config = read_label_config(self.data_dir / "train")
            n = len(train["inputs"])
            if (self.data_dir / "val").is_dir():
                if read_label_config(self.data_dir / "val") != self.label_config:
                    raise DataFileError(f"{self.data_dir}: its val and train pairs were "
                                        "labelled with different scorers or protocols")
                val = open_split(self.data_dir / "val", self._cache("val"))
                tr_idx, val_idx = np.arange(n), np.arange(len(val["inputs"]))
            else:  # hold out whole houses
                houses = np.unique(train["house_seed"])
                rng = np.random.default_rng(self.seed)
                k = max(1, round(self.val_fraction * len(houses))) if len(houses) > 1 else 0
                held = set(rng.choice(houses, size=k, replace=False).tolist()) if k else set()
                is_val = np.isin(train["house_seed"], list(held))
                if not is_val.any():
                    is_val[-max(1, n // 10):] = True
                tr_idx, val_idx = np.flatnonzero(~is_val), np.flatnonzero(is_val)
                val = train
            if self.train_pairs is not None:
                tr_idx = subset_by_episode(train["episode_id"], tr_idx, self.train_pairs)
            self.label_scale = self.fixed_scale or compute_label_scale(
                train["labels"], train["masks"], tr_idx, self.scale_quantile)
            log.info("POLoNet data: %d train, %d val pairs; label scale %s", len(tr_idx),
                     len(val_idx), self.label_scale)
            self.splits["train"] = PolonetPairs(train, tr_idx, self.label_scale,
                                                augment=self.augment, max_shift=self.max_shift)
            self.splits["val"] = PolonetPairs(val, val_idx, self.label_scale)
        if stage == "test":
            if self.label_scale is None:
                raise DataFileError("test set needs the label scale of a trained model; call "
                                    "setup('fit') first or pass data.label_scale")
            test = open_split(self.data_dir / "test", self._cache("test"))
            self.splits["test"] = PolonetPairs(test, np.arange(len(test["inputs"])),
                                               self.label_scale)

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        return DataLoader(self.splits[split], batch_size=self.batch_size, shuffle=shuffle,
                          num_workers=self.num_workers, persistent_workers=self.num_workers > 0,
                          drop_last=False)

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", False)
