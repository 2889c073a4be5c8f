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
:mod:`polo.metrics.claims`) into ``table.md``, ``table.csv`` and ``curves.png``. The rows and their
aggregates are :mod:`polo.metrics.rows`', the reading of run dirs :mod:`polo.metrics.run_dirs`',
the paper's numbers, names and cells :mod:`polo.metrics.table_cells`'.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from polo.errors import ConfigError
from polo.metrics.paired import PairedDiff
from polo.metrics.rows import (
    ANY_BETA,
    AUTHORS,
    COLUMNS,
    GT_DETECTOR,
    HABITAT_COLUMNS,
    NOISY_DETECTOR,
    RATIOS,
    Row,
    RowKey,
    Table,
    _beta,
    _fmt_beta,
    matches,
)
from polo.metrics.run_dirs import RunDir, find_run_dirs, incomplete_runs
from polo.metrics.table_cells import (
    AUTHORS_HEAD,
    _agent_name,
    _fmt,
    _spec,
    _table,
    authors_cells,
    display_name,
    paper_entry,
    paper_lookup,
    paper_numbers,
    row_name,
    spec_name,
    success_wilson,
)
from polo.provenance import digest, record_inputs, record_precision

# the table's names, with those defined by the modules above that its readers import from here
__all__ = [
    "ANY_BETA", "AUTHORS", "AUTHORS_HEAD", "COLUMNS", "DEFAULT_REFERENCE", "GT_DETECTOR",
    "HABITAT_COLUMNS", "NOISY_DETECTOR", "PAPER_KEYS", "RATIOS", "Row", "RowKey", "RunDir",
    "Table", "_agent_name", "_fmt", "_fmt_beta", "_spec", "_table", "authors_cells",
    "build_table", "detector_gaps", "display_name", "find_run_dirs", "incomplete_runs",
    "matches", "order_rows", "paired_rows", "paper_entry", "paper_lookup", "paper_numbers",
    "row_name", "spec_name", "success_wilson", "uses_beta",
]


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
