"""The results table: a sweep directory -> rows of aggregated metrics.

A sweep dir holds one run dir per job, each with an ``episodes.jsonl``. Records are grouped into
rows by (agent, beta, detector, split) *and the rest of the run's config*: episode shards of one
config (``runner.shard``) merge into one row, while runs that differ in any other key (for example
``agent.lambda_`` or ``runner.max_steps``) are separate rows, labelled by the keys that differ.
An episode id seen twice in a row counts once. Only the episodes of each run's latest request
(``run_request.json``) count, so the table agrees with the run's ``summary.json``; a run missing
some of them is marked incomplete. Run dirs with an ``error.txt`` are listed as failed, never
silently dropped. A row whose episodes come from different code (``code_hash``) or inputs is
refused unless ``accept_code_change``. Paper numbers are shown for test-split rows only. This
module returns data; :mod:`polo.metrics.report` renders it (with the claims of
:mod:`polo.metrics.claims`) into ``table.md``, ``table.csv`` and ``curves.png``.
"""

from __future__ import annotations

import functools
import json
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from polo.errors import ConfigError, DataFileError
from polo.metrics.episode import mean_ci95
from polo.metrics.paired import PairedDiff, paired_difference, wilson
from polo.provenance import (
    digest,
    input_changes,
    record_inputs,
    record_precision,
    strip_config,
)
from polo.results import read_episodes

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


@dataclass
class RunDir:
    """One job's directory as found in the sweep."""

    path: Path
    records: list[dict] = field(default_factory=list)
    corrupt_lines: list[int] = field(default_factory=list)
    error: str | None = None  # last line of error.txt (or why the results file is unreadable)
    config: dict | None = None  # flattened run_config.json without the shard keys (None: absent)
    requested: list[str] | None = None  # episode ids of the latest request (None: unknown)

    @property
    def missing(self) -> list[str]:
        """Requested episodes without a record."""
        have = {r.get("episode_id") for r in self.records}
        return [e for e in (self.requested or []) if e not in have]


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


# -- reading -------------------------------------------------------------------------------------
_EXC_LINE = re.compile(r"^[\w.]+(Error|Exception|Interrupt|Exit)\b")


def _error_line(path: Path) -> str:
    """The innermost exception line of a traceback (Hydra appends context after it)."""
    lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    if not lines:
        return "error.txt is empty"
    line = next((ln for ln in reversed(lines) if _EXC_LINE.match(ln)), lines[-1])
    return line if len(line) <= 300 else line[:297] + "..."


def _read_archives(sweep_dir: Path) -> list[RunDir]:
    """Committed, compressed records (``episodes*.jsonl.gz``): one run each, read as they are (no
    run config or request beside them; rows are told apart by the records' ``config_hash``)."""
    from polo.errors import DataFileError
    from polo.results import check_episodes, read_records

    out = []
    for gz in sorted(sweep_dir.rglob("episodes*.jsonl.gz")):
        run = RunDir(path=gz.with_name(gz.name.removesuffix(".jsonl.gz")))
        try:
            run.records = check_episodes(read_records(gz), gz.name)
        except DataFileError as exc:
            run.error = f"{gz.name}: unreadable ({str(exc).split(': ', 1)[-1]})"
        out.append(run)
    return out


def find_run_dirs(sweep_dir: Path, exclude: Path | None = None) -> list[RunDir]:
    """Every directory under ``sweep_dir`` with an episodes.jsonl or an error.txt, plus every
    compressed record file ``episodes*.jsonl.gz`` (published results)."""
    dirs = {p.parent for name in ("episodes.jsonl", "error.txt") for p in sweep_dir.rglob(name)}
    out = []
    for d in sorted(dirs):
        rel = d.relative_to(sweep_dir)
        if any(part.startswith(".") for part in rel.parts):  # .submitit, .hydra
            continue
        if exclude is not None and d == exclude:
            continue
        run = RunDir(path=d)
        err, summary = d / "error.txt", d / "summary.json"
        # an error.txt older than summary.json is from an attempt that a re-run then completed
        if err.exists() and not (summary.exists()
                                 and summary.stat().st_mtime >= err.stat().st_mtime):
            run.error = _error_line(err)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # corrupt trailing lines are reported in the table
            try:
                run.records, run.corrupt_lines = read_episodes(d / "episodes.jsonl")
            except DataFileError as exc:
                run.error = run.error or str(exc)
        run.config = _run_config(d)
        try:
            run.requested = [str(e) for e in
                             json.loads((d / "run_request.json").read_text())["episode_ids"]]
        except (OSError, ValueError, KeyError, TypeError):
            run.requested = None
        out.append(run)
    return out + _read_archives(sweep_dir)


# keys that differ between the shards of one row, or that never change a result
_SHARD_KEYS = ("runner.shard", "runner.num_shards", "runner.labels.beta")


def _flatten(node, prefix: str = "") -> dict:
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: json.dumps(node, sort_keys=True) if isinstance(node, list) else node}


def _run_config(run_dir: Path) -> dict | None:
    try:
        cfg = json.loads((run_dir / "run_config.json").read_text())
    except (OSError, ValueError):
        return None
    flat = _flatten(strip_config(cfg))
    return {k: v for k, v in flat.items() if k not in _SHARD_KEYS}


def incomplete_runs(runs: list[RunDir]) -> list[RunDir]:
    """Runs (without an error) that recorded only part of their latest request."""
    return [r for r in runs if r.error is None and r.missing]


def _row_split(run: RunDir, record: dict) -> str:
    if record.get("split"):
        return str(record["split"])
    return str((run.config or {}).get("runner.split", "?"))


def uses_beta(record: dict, legacy_beta_free=()) -> bool:
    """Whether beta changed the decisions of the agent that wrote ``record``: the agent's own
    ``uses_beta``, which every record carries. Records written before it was recorded fall back to
    ``legacy_beta_free``, the names of the agents known to ignore beta."""
    if "uses_beta" in record:
        return bool(record["uses_beta"])
    return str(record.get("agent", "?")) not in legacy_beta_free


def build_table(sweep_dir: str | Path, *, exclude: str | Path | None = None,
                legacy_beta_free: tuple[str, ...] | list[str] = (),
                accept_code_change: bool = False) -> Table:
    """Group every run dir's episodes into rows (shards merged, duplicate episode ids dropped).
    Rows of agents that ignore beta (:func:`uses_beta`: Max Coverage, Max Object Prob., FBE, ...)
    carry none, whatever ``agent.beta`` the run recorded (and it does not set their rows apart)."""
    legacy_beta_free = frozenset(legacy_beta_free)
    sweep_dir = Path(sweep_dir)
    runs = find_run_dirs(sweep_dir, Path(exclude) if exclude else None)
    rows: dict[tuple, Row] = {}
    seen: dict[tuple, set] = {}
    for run in runs:
        wanted = set(run.requested) if run.requested is not None else None
        for rec in run.records:
            agent = str(rec.get("agent", "?"))
            with_beta = uses_beta(rec, legacy_beta_free)
            key = (agent, _beta(rec.get("beta")) if with_beta else None,
                   str(rec.get("detector", "?")), _row_split(run, rec))
            cfg = dict(run.config or {})
            if not with_beta:
                cfg.pop("agent.beta", None)
            # the arithmetic the agent decided in sets rows apart like a config key: episodes
            # of a bf16 machine never merge with fp32 ones (polo.provenance.record_precision)
            prec = record_precision(rec)
            variant = (digest(cfg, 12) if run.config is not None
                       else str(rec.get("config_hash") or ""))
            if prec != "fp32":
                variant = f"{variant}-{prec}"
            cfg["precision"] = prec
            row = rows.setdefault((*key, variant), Row(*key, variant=variant, config=cfg))
            ids = seen.setdefault((*key, variant), set())
            rel = str(run.path.relative_to(sweep_dir)) or "."
            if rel not in row.run_dirs:
                row.run_dirs.append(rel)
                row.failed |= run.error is not None
                row.missing += len(run.missing) if run.error is None else 0
            eid = rec.get("episode_id")
            if wanted is not None and eid not in wanted:
                row.not_requested += 1
                continue
            if eid in ids:
                row.duplicates += 1
                continue
            ids.add(eid)
            row.episodes.append(rec)
            if rec.get("code_hash"):
                row.code_hashes.add(str(rec["code_hash"]))
            ident = json.dumps(record_inputs(rec), sort_keys=True)
            row.inputs[ident] = row.inputs.get(ident, 0) + 1
    out = list(rows.values())
    _label_variants(out)
    if not accept_code_change:
        _refuse_mixed(out)
    return Table(
        rows=out,
        failed=[r for r in runs if r.error is not None],
        corrupt=[r for r in runs if r.corrupt_lines],
        sweep_dir=sweep_dir,
    )


def _refuse_mixed(rows: list[Row]) -> None:
    """ConfigError naming the first row that mixes episodes of different code (``code_hash``)
    or inputs (:attr:`Row.input_changes`)."""
    for what, mixes in (("code", lambda r: sorted(r.code_hashes) if len(r.code_hashes) > 1
                         else []),
                        ("inputs", lambda r: r.input_changes)):
        mixed = [r for r in rows if mixes(r)]
        if mixed:
            r = mixed[0]
            detail = (f"code_hash {', '.join(mixes(r))}" if what == "code"
                      else "; ".join(mixes(r)[:3]))
            raise ConfigError("runner.accept_code_change", f"{len(mixed)} row(s) mix episodes "
                              f"of different {what}, e.g. {r.agent} beta={_fmt_beta(r.beta)} "
                              f"{r.detector} {r.split} ({detail}; run dirs "
                              f"{', '.join(r.run_dirs)}); re-run them with one code version "
                              "and one set of inputs or pass runner.accept_code_change=true")


def _label_variants(rows: list[Row]) -> None:
    """Rows sharing (agent, beta, detector, split) get a label of the config keys whose values
    differ between them (``agent.lambda_=0.2, runner.max_steps=300``). A row that decided in
    another precision than fp32 always says so (``precision=bf16``), alone or not: fp32 is the
    protocol every CPU reproduces, so only fp32 rows stand for the paper's rows (records written
    before the precision was recorded, ``unrecorded``, are labelled only beside other rows). So
    does a row whose episodes were capped below the simulator's step limit (``runner.max_steps``),
    which is then never paired or matched as a full-length row."""
    groups: dict[RowKey, list[Row]] = {}
    for r in rows:
        groups.setdefault(r.key, []).append(r)
    for group in groups.values():
        if len(group) < 2:
            parts = []
            prec = group[0].config.get("precision", "fp32")
            if prec not in ("fp32", "unrecorded"):
                parts.append(f"precision={prec}")
            cap = _step_cap(group[0].config)
            if cap:  # episodes cut short of the simulator's limit: never a paper row, unflagged
                parts.append(cap)
            swapped = _swapped_scorer(group[0].config)
            if swapped:  # scorer@agent.scorer=...: not the agent its name says
                parts.append(swapped)
            group[0].label = ", ".join(parts)
            continue
        keys = sorted({k for r in group for k in r.config})
        differ = [k for k in keys if len({json.dumps(r.config.get(k), default=str)
                                          for r in group}) > 1]
        for r in group:
            parts = [f"{k}={r.config.get(k)}" for k in differ[:4]]
            if len(differ) > 4:
                parts.append(f"+{len(differ) - 4} more")
            r.label = ", ".join(parts) if parts else f"config {r.variant or '?'}"


@functools.lru_cache(maxsize=64)
def _default_scorer_target(agent: str) -> str | None:
    """The ``_target_`` of the scorer ``conf/agent/<agent>.yaml`` picks (following the scorer
    YAMLs' own defaults), None for an agent without one or without a YAML here."""
    import yaml

    from polo.config import CONF_DIR

    def load(path: Path) -> dict:
        try:
            return yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError):
            return {}

    entries = load(CONF_DIR / "agent" / f"{agent}.yaml").get("defaults") or []
    option = next((e["/scorer@scorer"] for e in entries
                   if isinstance(e, dict) and "/scorer@scorer" in e), None)
    for _ in range(5):  # a scorer YAML may take its _target_ from another (polo_r -> polo)
        if option is None:
            return None
        node = load(CONF_DIR / "scorer" / f"{option}.yaml")
        if "_target_" in node:
            return str(node["_target_"])
        option = next((e for e in node.get("defaults") or [] if isinstance(e, str)
                       and e != "_self_"), None)
    return None


def _swapped_scorer(config: dict) -> str:
    """``scorer=<Class>`` when a row's agent ran another scorer than its own YAML's (a
    ``scorer@agent.scorer=...`` swap), else ""."""
    agent, target = config.get("agent.name"), config.get("agent.scorer._target_")
    if not agent or not target:
        return ""
    default = _default_scorer_target(str(agent))
    return f"scorer={str(target).rsplit('.', 1)[-1]}" if default and default != target else ""


def _step_cap(config: dict) -> str:
    """``runner.max_steps=N`` when a row's run capped its episodes below the simulator's step
    limit (``sim.max_steps``), else ""."""
    cap, limit = config.get("runner.max_steps"), config.get("sim.max_steps")
    try:
        short = cap is not None and limit is not None and int(cap) < int(limit)
    except (TypeError, ValueError):
        short = False
    return f"runner.max_steps={cap}" if short else ""


def order_rows(rows: list[Row], order: list[str] | None) -> list[Row]:
    """Paper order of agents first (then the rest by name); ground truth after noisy perception."""
    rank = {a: i for i, a in enumerate(order or [])}

    def key(r: Row):
        return (rank.get(r.agent, len(rank)), r.agent, r.split, r.detector == GT_DETECTOR,
                r.detector, -1.0 if r.beta is None else r.beta)

    return sorted(rows, key=key)


# -- paper numbers -------------------------------------------------------------------------------
# the keys of the paper mapping (conf/table/paper.yaml) that the table reads
PAPER_KEYS = ("names", "legacy_beta_free", "order", "rows", "paired_reference", "paired_pairs",
              "claims")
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


def paper_entry(paper: dict | None, spec: dict) -> dict:
    """The entry of the paper's ``rows`` with the agent, beta and detector of ``spec`` ({} if
    none)."""
    for p in (paper or {}).get("rows", []) or []:
        if (p.get("agent") == spec.get("agent") and _beta(p.get("beta")) == _beta(spec.get("beta"))
                and p.get("detector", NOISY_DETECTOR) == spec.get("detector", NOISY_DETECTOR)):
            return p
    return {}


def paper_numbers(paper: dict | None, spec: dict) -> dict:
    """The paper's numbers for a row spec: ``{metric: value}``; unknown metrics are absent."""
    return {k: float(v) for k, v in paper_entry(paper, spec).items()
            if k in dict.fromkeys(c[0] for c in COLUMNS) and v is not None}


def _spec(row: Row) -> dict:
    return {"agent": row.agent, "beta": row.beta, "detector": row.detector}


def paper_lookup(paper: dict | None, row: Row) -> dict:
    """The paper's numbers for a row: ``{metric: value}``; unknown metrics are absent. Only a
    test-split row with the paper's settings (no variant label) is compared with the paper."""
    if row.split != "test" or row.label:
        return {}
    return paper_numbers(paper, _spec(row))


def display_name(paper: dict | None, agent: str) -> str:
    return str(((paper or {}).get("names") or {}).get(agent, agent))


def spec_name(paper: dict | None, spec: dict) -> str:
    """``POLoNet β=5``, ``FBE (gt)``: a row spec's name (the noisy detector is not named)."""
    beta = _beta(spec.get("beta"))
    det = spec.get("detector", NOISY_DETECTOR)
    return (display_name(paper, str(spec.get("agent")))
            + ("" if beta is None else f" β={_fmt_beta(beta)}")
            + ("" if det == NOISY_DETECTOR else f" ({det})"))


# -- formatting ----------------------------------------------------------------------------------
def _fmt(m: float, h: float, decimals: int) -> str:
    if math.isnan(m):
        return "n/a"
    if math.isnan(h):
        return f"{m:.{decimals}f}"
    return f"{m:.{decimals}f} ± {h:.{decimals}f}"


def _fmt_paper(v: float | None, decimals: int) -> str:
    """A paper number with at least the column's decimals and as many as the paper prints."""
    if v is None:
        return "n/a"
    s = f"{v:.{decimals}f}"
    return s if float(s) == v else f"{v:g}"


def _fmt_beta(b: float | None) -> str:
    """A beta as a reader wants it: 1, 3, 5, or 0.508 for a tuned one (the CSV keeps it all)."""
    return "-" if b is None else f"{b:.3g}"


def success_wilson(row: Row) -> str:
    """``52.5 [45.6, 59.3]``: success (%) with its Wilson 95% interval."""
    lo, hi = row.wilson()
    return "n/a" if not row.episodes else (f"{100 * row.successes / len(row.episodes):.1f} "
                                           f"[{100 * lo:.1f}, {100 * hi:.1f}]")


def detector_gaps(table: Table, paper: dict | None = None) -> list[dict]:
    """Ground-truth minus noisy-detector difference for every row that has both."""
    out = []
    for gt in table.rows:
        if gt.detector != GT_DETECTOR:
            continue
        for noisy in table.rows:
            if (noisy.detector != GT_DETECTOR and (noisy.agent, noisy.beta, noisy.split)
                    == (gt.agent, gt.beta, gt.split)):
                gap = {"agent": gt.agent, "beta": gt.beta, "split": gt.split,
                       "noisy_detector": noisy.detector}
                for key, _, scale, _ in COLUMNS:
                    gap[f"{key}_gt"] = gt.metric(key, scale)[0]
                    gap[f"{key}_noisy"] = noisy.metric(key, scale)[0]
                    gap[f"{key}_gap"] = gap[f"{key}_gt"] - gap[f"{key}_noisy"]
                pg, pn = paper_lookup(paper, gt), paper_lookup(paper, noisy)
                gap["paper_success_gap"] = (
                    pg["success"] - pn["success"] if "success" in pg and "success" in pn else None
                )
                out.append(gap)
    return out


DEFAULT_REFERENCE = {"agent": "polonet", "beta": 5.0, "detector": NOISY_DETECTOR}


def paired_rows(table: Table, paper: dict | None = None,
                order: list[str] | None = None) -> list[tuple[Row, Row, PairedDiff]]:
    """(row A, row B, A's success minus B's on their common episodes): the reference
    ``paper["paired_reference"]`` (default POLoNet beta 5 with the noisy detector) against every
    other row of its split and detector, then the pairs ``paper["paired_pairs"]``
    (``[[{agent, beta, detector}, {agent, beta, detector}], ...]``, A minus B) of one split. A
    pair whose rows are absent is skipped, and so is a pair already listed the other way round."""
    rows = order_rows(table.rows, order)
    ref_spec = (paper or {}).get("paired_reference") or DEFAULT_REFERENCE
    pairs: list[tuple[Row, Row]] = []
    for ref in (r for r in rows if matches(r, ref_spec)):
        pairs += [(ref, r) for r in rows
                  if r is not ref and (r.split, r.detector) == (ref.split, ref.detector)]
    for a_spec, b_spec in (paper or {}).get("paired_pairs") or []:
        for a in (r for r in rows if matches(r, a_spec)):
            pairs += [(a, b) for b in rows if matches(b, b_spec) and b.split == a.split
                      and (a, b) not in pairs and (b, a) not in pairs]
    out = []
    for a, b in pairs:
        d = a.versus(b)
        if d.n:
            out.append((a, b, d))
    return out


def _agent_name(paper: dict | None, r: Row) -> str:
    """Display name of a row's agent, with the label of what sets the row apart (if any)."""
    return display_name(paper, r.agent) + (f" [{r.label}]" if r.label else "")


def row_name(paper: dict | None, r: Row) -> str:
    """``POLoNet β=5 (gt) [agent.lambda_=0.2]``: a row's name in the pair and claim lists."""
    return spec_name(paper, _spec(r)) + (f" [{r.label}]" if r.label else "")


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    return (["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            + ["| " + " | ".join(cells) + " |" for cells in body])


AUTHORS_HEAD = [t for (_, title), c in zip(AUTHORS, COLUMNS, strict=True)
                for t in (title, f"Paper {c[1]}")]


def authors_cells(row: Row | None, paper_nums: dict) -> list[str]:
    """Cells under :data:`AUTHORS_HEAD`: each aggregate as the authors compute it (n/a for an
    absent row), then the paper's number."""
    cells = []
    for (key, _), (_, _, _, d) in zip(AUTHORS, COLUMNS, strict=True):
        if row is None:
            ours = "n/a"
        else:
            ours = success_wilson(row) if key == "success" else _fmt(row.authors(key), math.nan, d)
        cells += [ours, _fmt_paper(paper_nums.get(key), d)]
    return cells
