"""``scorer=polonet``: POLoNet's two output channels in place of the exact POLo sums.

``score = (explore + beta * exploit) * exp(-lambda_ * path_cost)`` at the candidate cells, where
``explore``/``exploit`` are the network's outputs times the label scales stored in the checkpoint.
One network serves every beta and lambda.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from polo.errors import CheckpointError, ConfigError, check_choice, check_range
from polo.learning.checkpoint import label_elevation, load_checkpoint, resolve_checkpoint
from polo.learning.features import polonet_input
from polo.learning.precision import autocast
from polo.learning.precision import resolve as resolve_precision
from polo.scoring.polo import combine_sums
from polo.types import ScoringGrid


class PoloNetScorer:
    """Scores candidate cells of a :class:`ScoringGrid` with a trained POLoNet.

    Args:
        checkpoint: a ``polonet-v1`` file (None: the shipped ``polonet.pt``; a bare name: that
            file of ``polo/assets/polonet``, see :func:`resolve_checkpoint`).
        device: torch device ("cpu", "cuda", ...).
        num_threads: torch intra-op threads to use (None: leave torch's setting alone). Note it
            is a process-wide torch setting.
        precision: ``auto`` (bf16 autocast where the device runs bf16 natively, else fp32),
            ``bf16`` or ``fp32`` (:mod:`polo.learning.precision`).
        elevation_deg: None: the elevations of the exact score the checkpoint's labels were made
            with (:func:`label_elevation`); a ``[lowest, highest]`` range must be that one
            (the network cannot score another ray set: relabel and retrain for one).
    """

    name = "polonet"
    uses_beta = True  # predicts both POLo sums

    def __init__(self, *, checkpoint: str | None, device: str, num_threads: int | None,
                 precision: str, elevation_deg: list[float] | None):
        check_choice("scorer.device", str(device).split(":")[0], ("cpu", "cuda", "mps"))
        if num_threads is not None:
            check_range("scorer.num_threads", num_threads, 1)
            torch.set_num_threads(int(num_threads))
        self.checkpoint = resolve_checkpoint(checkpoint)
        self.device = torch.device(device)
        self.precision = resolve_precision(precision, self.device.type, key="scorer.precision")
        self.net, meta = load_checkpoint(self.checkpoint, device=str(self.device))
        if self.net.out_channels != 2:
            raise CheckpointError(f"POLoNet checkpoint {self.checkpoint} predicts "
                                  f"{self.net.out_channels} channels; a scorer needs 2 "
                                  "(exploration, exploitation)")
        self.meta = {k: v for k, v in meta.items() if k not in ("state_dict", "file_digest")}
        self.loaded_files = {"scorer.checkpoint": meta["file_digest"]}  # the run's identity
        labelled = label_elevation(meta)
        if elevation_deg is not None and (
                labelled is None or not np.allclose(np.asarray(elevation_deg, float), labelled)):
            raise ConfigError("scorer.elevation_deg", f"{list(elevation_deg)} is not the ray set "
                              f"of {Path(self.checkpoint).name}'s labels "
                              f"({labelled or 'every elevation'}); leave it null, pick the "
                              "checkpoint labelled so, or relabel (runner=datagen) and retrain")
        self.elevation_deg = labelled  # what the predicted sums count (records show it)
        self.label_scale = np.asarray(meta["label_scale"], dtype=np.float32)
        self._scale_t = torch.as_tensor(self.label_scale, device=self.device).view(-1, 1, 1)
        self._last: tuple[ScoringGrid, np.ndarray] | None = None

    # -- network ---------------------------------------------------------------------------------
    def predict(self, inputs: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Batched forward on POLoNet inputs ``[B, 15, Y, X]`` -> POLo sums ``[B, 2, Y, X]``
        (label normalisation undone, clamped at 0). Pads with free voxels (0) to the network's
        divisor, which changes no exact sum."""
        x = torch.as_tensor(inputs, device=self.device, dtype=torch.float32)
        if x.ndim == 3:
            x = x[None]
        h, w = x.shape[-2:]
        d = self.net.divisor
        ph, pw = (-h) % d, (-w) % d
        if ph or pw:
            x = torch.nn.functional.pad(x, (0, pw, 0, ph), value=0.0)
        with torch.inference_mode(), autocast(self.precision, self.device.type):
            out = self.net(x)[..., :h, :w].float()
        return out.clamp_min(0.0) * self._scale_t

    def dense(self, grid: ScoringGrid) -> np.ndarray:
        """float32 ``(2, Y, X)``: predicted exploration and exploitation sums at every cell.
        The last grid's prediction is reused when asked again for the same grid object (an
        agent's lazy re-selection scores batches of candidates on one grid)."""
        if self._last is not None and self._last[0] is grid:
            return self._last[1]
        layers = grid.state.shape[0]
        if layers != self.net.in_channels:
            raise CheckpointError(f"POLoNet checkpoint {self.checkpoint} takes "
                                  f"{self.net.in_channels} height layers, the map has {layers} "
                                  f"(mapper.height / {grid.grid.resolution} m); use a checkpoint "
                                  "trained on this map height")
        out = self.predict(polonet_input(grid))[0].cpu().numpy()
        self._last = (grid, out)
        return out

    # -- scorer interface ------------------------------------------------------------------------
    def select_candidates(self, mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Every True cell of ``mask``: one forward pass scores the whole grid anyway."""
        return np.argwhere(np.asarray(mask, bool)).astype(np.int64)

    def sums(self, grid: ScoringGrid, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted (exploration, exploitation) sums at ``candidates`` ``(N, 2)`` (iy, ix)."""
        cand = np.asarray(candidates, dtype=np.int64).reshape(-1, 2)
        dense = self.dense(grid)
        return dense[0, cand[:, 0], cand[:, 1]], dense[1, cand[:, 0], cand[:, 1]]

    def score(self, grid: ScoringGrid, candidates: np.ndarray, path_cost: np.ndarray,
              beta: float, lambda_: float) -> np.ndarray:
        """POLo score (eq. 3) with the network's sums: ``(e + beta x) exp(-lambda_ d)``."""
        return combine_sums(*self.sums(grid, candidates), path_cost, beta, lambda_)
