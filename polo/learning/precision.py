"""Numeric precision of POLoNet: bf16 autocast where the hardware runs it natively, else fp32.

On CPUs with AVX-512 BF16 or AMX (Intel Cooper Lake / Sapphire Rapids and newer, AMD Zen 4+),
``torch.autocast("cpu", dtype=torch.bfloat16)`` runs the U-Net's convolutions through oneDNN's
bf16 kernels: ~4x faster training and ~3x faster inference than fp32 on the project's machine
(``benchmarks/polonet.py``). Elsewhere bf16 is emulated and slower than fp32, so ``auto`` falls
back to fp32. One setting, three values:

* ``auto`` - bf16 where :func:`bf16_supported` says the device runs it natively, else fp32;
* ``bf16`` - always bf16 autocast (slow but correct where emulated);
* ``fp32`` - never.
"""

from __future__ import annotations

import contextlib
import functools

import torch

from polo.errors import check_choice

CHOICES = ("auto", "bf16", "fp32")


@functools.cache
def bf16_supported(device_type: str = "cpu") -> bool:
    """Whether ``device_type`` runs bf16 matrix kernels natively."""
    if device_type == "cuda":
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    if device_type != "cpu":
        return False
    cpu = getattr(torch, "cpu", None)
    for probe in ("_is_avx512_bf16_supported", "_is_amx_tile_supported"):
        fn = getattr(cpu, probe, None)
        if fn is not None:
            try:
                if fn():
                    return True
            except Exception:  # noqa: BLE001 - a private probe; treat failure as "no"
                pass
    try:  # older torch: read the CPU flags
        with open("/proc/cpuinfo") as f:
            flags = f.read()
        return "avx512_bf16" in flags or "amx_bf16" in flags
    except OSError:
        return False


def resolve(precision: str, device_type: str = "cpu", *, key: str = "precision") -> str:
    """``auto`` / ``bf16`` / ``fp32`` -> the precision actually used (``bf16`` or ``fp32``)."""
    check_choice(key, precision, CHOICES)
    if precision == "auto":
        return "bf16" if bf16_supported(device_type) else "fp32"
    return precision


def autocast(precision: str, device_type: str = "cpu"):
    """Context manager: bf16 autocast for ``precision == "bf16"``, else a no-op."""
    if precision == "bf16":
        return torch.autocast(device_type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


def lightning_precision(precision: str, accelerator: str = "cpu") -> str:
    """The Lightning ``Trainer(precision=...)`` for a project setting. Project values (``auto``,
    ``bf16``, ``fp32``) map to ``bf16-mixed`` / ``32-true``; Lightning's own strings (``16-mixed``,
    ``bf16-true``, ...) pass through unchanged."""
    if precision not in CHOICES:
        return precision
    gpu = accelerator in ("gpu", "cuda") or (accelerator == "auto" and torch.cuda.is_available())
    device = "cuda" if gpu else "cpu"
    return "bf16-mixed" if resolve(precision, device) == "bf16" else "32-true"
