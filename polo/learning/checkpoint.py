"""The POLoNet checkpoint: a plain ``torch.save`` dict, loadable with ``weights_only=True``.

Keys: ``format`` (``"polonet-v1"``), ``model`` (the :class:`PoloUNet` keyword arguments),
``state_dict``, ``label_scale`` (per-channel divisor of the labels: the network predicts
``sum / label_scale``; multiply to get POLo sums back), ``input_size``, ``metrics``,
``code_version`` and free-form ``info`` (data, commands; ``info["labels"]`` is the exact scorer
and search protocol its training labels were made with, see :func:`label_elevation`). The
Lightning ``.ckpt`` files of a training run are for resuming; this file is what the scorer loads.
"""

from __future__ import annotations

import io
from pathlib import Path

import torch

from polo.errors import CheckpointError
from polo.learning.unet import PoloUNet
from polo.provenance import file_digest
from polo.results import atomic_path

FORMAT = "polonet-v1"
ASSETS = Path(__file__).resolve().parent.parent / "assets" / "polonet"
DEFAULT_CHECKPOINT = str(ASSETS / "polonet.pt")
MAKE_COMMAND = ("python run.py runner=datagen && python run.py runner=train "
                "(see polo/assets/polonet/README.md)")


def save_checkpoint(path: str | Path, *, net: PoloUNet, model_kwargs: dict,
                    label_scale: list[float], input_size: int = 192,
                    metrics: dict | None = None, info: dict | None = None) -> Path:
    """Write the checkpoint atomically (a crash never leaves a half-written file)."""
    from polo.provenance import code_version

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "model": dict(model_kwargs),
        "state_dict": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
        "label_scale": [float(s) for s in label_scale],
        "input_size": int(input_size),
        "metrics": dict(metrics or {}),
        "code_version": code_version(),
        "info": dict(info or {}),
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return path


def load_checkpoint(path: str | Path, *, device: str = "cpu") -> tuple[PoloUNet, dict]:
    """Load the network (in eval mode) and the checkpoint dict, plus ``file_digest``: the digest
    of the bytes loaded (:func:`polo.provenance.file_digest`; part of a run's identity).
    CheckpointError on any problem."""
    path = Path(path)
    hint = f"make it with: {MAKE_COMMAND}"
    if not path.is_file():
        what = "is not a file" if path.exists() else "not found"
        raise CheckpointError(f"POLoNet checkpoint {path} {what}; {hint}")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CheckpointError(f"POLoNet checkpoint {path} cannot be read "
                              f"({exc.strerror or exc})") from None
    try:
        payload = torch.load(io.BytesIO(data), map_location=device, weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means a corrupt file
        raise CheckpointError(f"POLoNet checkpoint {path} is corrupt "
                              f"({type(exc).__name__}); {hint}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"POLoNet checkpoint {path} is not a {FORMAT} file; {hint}")
    try:
        net = PoloUNet(**payload["model"])
        net.load_state_dict(payload["state_dict"])
        scale = [float(s) for s in payload["label_scale"]]
        if len(scale) != net.out_channels or min(scale) <= 0:
            raise ValueError("bad label_scale")
    except Exception as exc:  # noqa: BLE001 - missing keys, shape mismatch, bad values
        raise CheckpointError(f"POLoNet checkpoint {path} does not match the model "
                              f"({type(exc).__name__}: {str(exc).splitlines()[0][:120]}); "
                              f"{hint}") from None
    net.to(device).eval()
    return net, {**payload, "file_digest": file_digest(data)}


def resolve_checkpoint(name: str | Path | None) -> str:
    """The file a scorer's ``checkpoint`` names: None = the shipped ``polonet.pt``; a bare file
    name (no directory part) = that file of ``polo/assets/polonet`` when it exists there (the
    checkpoints a protocol names); anything else = a path."""
    if name is None or str(name) == "":
        return DEFAULT_CHECKPOINT
    p = Path(name)
    if p.parent == Path(".") and not p.is_file() and (ASSETS / p.name).is_file():
        return str(ASSETS / p.name)
    return str(p)


def label_elevation(meta: dict) -> list[float] | None:
    """The elevation range ``[lowest, highest]`` (degrees) of the exact scorer's rays that made
    a checkpoint's labels; None = every elevation (also for checkpoints that predate the
    record: they were all labelled so)."""
    labels = (meta.get("info") or {}).get("labels") or {}
    elev = (labels.get("scorer") or {}).get("elevation_deg")
    return None if elev is None else [float(e) for e in elev]
