"""User-facing errors: each carries a one-line message naming the bad key or file.

``run.py`` prints ``PoloError`` messages as a single line and exits with status 2; everything
else is a bug and keeps its traceback.
"""

from __future__ import annotations

import math


class PoloError(Exception):
    """An error caused by user input (config, checkpoint, data file), not by a bug."""


class ConfigError(PoloError, ValueError):
    """A config value is out of range or unknown. ``key`` is the dotted config path."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"config error: {key}: {message}")


class CheckpointError(PoloError):
    """A checkpoint is missing or cannot be loaded."""


class DataFileError(PoloError):
    """A data or results file is missing or corrupt."""


class RunDirBusy(PoloError):
    """Another process holds the run dir's lock: this one must not write anything into it."""


def check_range(
    key: str,
    value: float,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> None:
    """Raise ConfigError unless ``lo <= value <= hi`` (strict where ``*_open``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(key, f"expected a number, got {value!r}") from None
    bad = math.isnan(v)
    if lo is not None:
        bad |= v <= lo if lo_open else v < lo
    if hi is not None:
        bad |= v >= hi if hi_open else v > hi
    if bad:
        lb = "(" if lo_open else "["
        hb = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ConfigError(key, f"{value!r} is outside {lb}{lo_s}, {hi_s}{hb}")


def check_choice(key: str, value: str, choices) -> None:
    if value not in choices:
        raise ConfigError(key, f"unknown value {value!r}; choose one of {sorted(choices)}")


def check_int(key: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """Raise ConfigError unless ``value`` is a whole number in ``[lo, hi]``; return it as int.

    Counts (episodes, shards, steps) are never silently rounded: ``1.5`` and ``True`` are refused,
    ``2.0`` is accepted as 2."""
    if isinstance(value, bool):
        raise ConfigError(key, f"expected a whole number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(key, f"expected a whole number, got {value!r}") from None
    if not math.isfinite(v) or not v.is_integer():
        raise ConfigError(key, f"expected a whole number, got {value!r}")
    check_range(key, v, lo, hi)
    return int(v)


def build_params(cls, values, key: str):
    """``cls(**values)`` for a parameter dataclass ``cls`` (validated in its ``__post_init__``);
    an unknown or missing field raises ConfigError naming ``<key>.<field>``."""
    import dataclasses

    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}", f"unknown key; {cls.__name__} takes {names}")
    missing = [n for n in names if n not in values]
    if missing:
        raise ConfigError(f"{key}.{missing[0]}", f"has no value ({cls.__name__} needs {names})")
    return cls(**values)
