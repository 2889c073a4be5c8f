"""The rows of the results table (:class:`Row`, :class:`Table`): the paper's columns, the
aggregates of one row's episodes, and which row a spec of the paper names (:func:`matches`)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from polo.metrics.episode import mean_ci95
from polo.metrics.paired import PairedDiff, paired_difference, wilson
from polo.metrics.run_dirs import RunDir
from polo.provenance import input_changes

# (record key, column title, scale, decimals): the paper's columns
COLUMNS = (
    ("success", "Success (%)", 100.0, 1),
    ("spl", "SPL", 1.0, 3),
    ("e_d", "E/D", 1.0, 2),
    ("cp_d", "CP/D", 1.0, 3),
)
# Habitat's other ObjectNav measures, per-episode means (records older than them show n/a)
HABITAT_COLUMNS = (
    ("softspl", "SoftSPL", 1.0, 3),
    ("distance_to_goal", "Distance to goal (m)", 1.0, 2),
)
GT_DETECTOR = "gt"
# E/D and CP/D as the authors' code computes them: total area over total path length
RATIOS = {"e_d": "explored_area", "cp_d": "checked_area"}
# (record key, column title): the paper's columns aggregated as the authors do (Row.authors)
AUTHORS = (
    ("success", "Success (%) [Wilson 95%]"),
    ("spl", "SPL"),
    ("e_d", "E/D (Σ/Σ)"),
    ("cp_d", "CP/D (Σ/Σ)"),
)

RowKey = tuple[str, "float | None", str, str]  # (agent, beta, detector, split)


def _beta(value) -> float | None:
    if value is None:
        return None
    try:
        b = float(value)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(b) else b


def _fmt_beta(b: float | None) -> str:
    """A beta as a reader wants it: 1, 3, 5, or 0.508 for a tuned one (the CSV keeps it all)."""
    return "-" if b is None else f"{b:.3g}"


@dataclass
class Row:
    """One table row: every unique episode of one (agent, beta, detector, split)."""

    agent: str
    beta: float | None
    detector: str
    split: str
    episodes: list[dict] = field(default_factory=list)
    run_dirs: list[str] = field(default_factory=list)
    duplicates: int = 0
    failed: bool = False  # some run dir of this row has an error.txt
    variant: str = ""  # hash of the run config beyond the key ("" = unknown)
    label: str = ""  # the config keys that set this row apart from rows of the same key
    config: dict = field(default_factory=dict)
    missing: int = 0  # requested episodes not recorded (incomplete runs)
    not_requested: int = 0  # recorded episodes outside the latest request (not counted)
    code_hashes: set = field(default_factory=set)
    inputs: dict = field(default_factory=dict)  # canonical JSON of record_inputs -> episodes

    @property
    def input_changes(self) -> list[str]:
        """What differs between the inputs this row's episodes were run with (loaded files,
        package versions, render backend, precision; :func:`polo.provenance.input_changes`)."""
        runs = [json.loads(k) for k in self.inputs]
        return sorted({c for a in runs for b in runs for c in input_changes(a, b)})

    @property
    def key(self) -> RowKey:
        return (self.agent, self.beta, self.detector, self.split)

    @property
    def status(self) -> str:
        if self.failed:
            return "failed"
        if self.missing:
            return f"incomplete ({len(self.episodes)} of {len(self.episodes) + self.missing})"
        return "ok"

    def metric(self, key: str, scale: float = 1.0) -> tuple[float, float]:
        m, h = mean_ci95([float(r[key]) for r in self.episodes if r.get(key) is not None])
        return m * scale, h * scale

    @property
    def successes(self) -> int:
        return int(round(sum(float(e.get("success") or 0) for e in self.episodes)))

    def wilson(self) -> tuple[float, float]:
        """Wilson 95% interval of the success rate (fractions)."""
        return wilson(self.successes, len(self.episodes))

    def versus(self, other: Row) -> PairedDiff:
        """This row's success minus ``other``'s on the episodes both ran (paired)."""
        return paired_difference(*({r["episode_id"]: float(r["success"]) for r in row.episodes}
                                   for row in (self, other)))

    def authors(self, key: str) -> float:
        """A column aggregated as the paper's authors do (:data:`AUTHORS`): success as a
        fraction, SPL over all episodes, E/D and CP/D as ratios of sums."""
        if key in RATIOS:
            return self.ratio(RATIOS[key])
        return self.metric(key)[0]

    def ratio(self, key: str, per: str = "path_length") -> float:
        """Sum of ``key`` over the episodes that have both, over the sum of ``per``."""
        pairs = [(float(e[key]), float(e[per])) for e in self.episodes
                 if e.get(key) is not None and e.get(per) is not None]
        den = sum(b for _, b in pairs)
        return sum(a for a, _ in pairs) / den if den > 0 else math.nan

    def curve(self, key: str) -> np.ndarray:
        """Mean per-step curve over episodes; an episode that ended early holds its last value."""
        curves = [np.asarray(r[key], dtype=float) for r in self.episodes if r.get(key)]
        if not curves:
            return np.zeros(0)
        n = max(len(c) for c in curves)
        padded = np.stack([np.pad(c, (0, n - len(c)), mode="edge") for c in curves])
        return padded.mean(axis=0)


@dataclass
class Table:
    rows: list[Row]
    failed: list[RunDir]
    corrupt: list[RunDir]
    sweep_dir: Path

    def row(self, agent: str, beta: float | None, detector: str, split: str | None = None):
        for r in self.rows:
            if (r.agent, r.beta, r.detector) == (agent, _beta(beta), detector) and (
                split is None or r.split == split
            ):
                return r
        return None

    def find(self, spec: dict, split: str) -> Row | None:
        """The row of ``split`` with the paper's settings that ``spec`` names (:func:`matches`)."""
        return next((r for r in self.rows if r.split == split and matches(r, spec)), None)


NOISY_DETECTOR = "detic_like"  # the detector a row spec means when it names none
ANY_BETA = "any"  # a row spec's beta that matches every beta (the tuned row's comes from a study)


def matches(row: Row, spec: dict) -> bool:
    """Whether ``row`` is the row a spec ``{agent, beta, detector}`` names: beta absent or null
    for agents without one, ``any`` for a row whose beta is not known in advance (a tuned row),
    detector absent for the noisy (DETIC-like) one; a row with other settings than the paper's (a
    variant label) matches no spec."""
    beta = spec.get("beta")
    return (row.agent == spec.get("agent")
            and (row.beta is not None if beta == ANY_BETA else row.beta == _beta(beta))
            and row.detector == spec.get("detector", NOISY_DETECTOR) and not row.label)
