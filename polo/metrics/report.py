"""The results table rendered and written: ``table.md`` (the authors' aggregates beside the
paper's, per-episode means, outcomes, the ground-truth gap, paired differences, the claims),
``table.csv``, ``curves.png``, ``detector_gap.json`` and ``claims.json``. The rows come from
:mod:`polo.metrics.table`, the claims' verdicts from :mod:`polo.metrics.claims`; this module
only renders (one entry, :func:`write_table`, used by ``runner=table`` and the sweep callback).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from polo.metrics.claims import check_claims, claims_markdown, touches
from polo.metrics.search import CSV_FIELDS as OUTCOME_CSV_FIELDS
from polo.metrics.search import csv_fields as outcome_csv
from polo.metrics.search import outcomes_markdown
from polo.metrics.table import (
    AUTHORS_HEAD,
    COLUMNS,
    GT_DETECTOR,
    HABITAT_COLUMNS,
    RATIOS,
    Row,
    Table,
    _agent_name,
    _fmt,
    _fmt_beta,
    _spec,
    _table,
    authors_cells,
    build_table,
    detector_gaps,
    display_name,
    order_rows,
    paired_rows,
    paper_entry,
    paper_lookup,
    row_name,
)
from polo.provenance import display_path
from polo.results import atomic_path, write_text_atomic


def _authors_section(rows: list[Row], paper: dict | None) -> list[str]:
    """Our aggregates as the authors compute them, each beside the paper's number."""
    head = ["Agent", "β", "Detector", "Split", "Episodes", *AUTHORS_HEAD]
    body, notes = [], []
    for r in rows:
        p = paper_lookup(paper, r)
        body.append([_agent_name(paper, r) + ("" if r.status == "ok" else f" ({r.status})"),
                     _fmt_beta(r.beta), r.detector, r.split, str(len(r.episodes)),
                     *authors_cells(r, p)])
        note = paper_entry(paper, _spec(r)).get("note") if p else None
        if note:
            notes.append(f"- {row_name(paper, r)}: {note}")
    return ["## Aggregated as the paper's authors do, beside the paper", "",
            "Success: the share of successful episodes, with a Wilson 95% interval for a "
            "proportion. SPL: the mean over all episodes (a failure counts 0). E/D and CP/D: "
            "ratios of sums, total explored / closely checked area over total path length, as "
            "the authors' code computes them, so one short episode cannot inflate them. The "
            "paper columns are the paper's Table II (Wang & Soh, ICRA 2024: 200 test episodes, "
            "DETIC perception), aggregated the same way; they stand beside test-split rows with "
            "the paper's settings (n/a = not reported).", "",
            *_table(head, body), *([""] + notes if notes else [])]


def _means_section(rows: list[Row], paper: dict | None) -> list[str]:
    """Per-episode means with Student-t intervals."""
    head = ["Agent", "β", "Detector", "Split", "Episodes", "Success (%)", "SPL",
            "E/D (per-episode mean)", "CP/D (per-episode mean)",
            *(title for _, title, _, _ in HABITAT_COLUMNS)]
    body = [[_agent_name(paper, r) + ("" if r.status == "ok" else f" ({r.status})"),
             _fmt_beta(r.beta), r.detector, r.split, str(len(r.episodes))]
            + [_fmt(*r.metric(k, s), d) for k, _, s, d in (*COLUMNS, *HABITAT_COLUMNS)]
            for r in rows]
    return ["", "## Per-episode means", "",
            "Mean ± 95% confidence interval (Student t) over episodes. Success and SPL are the "
            "numbers above with another interval; E/D and CP/D here average each episode's own "
            "ratio, which a short episode can inflate, so they are not the paper's measure. "
            "SoftSPL and the final distance to the goal (geodesic, to the success region) are "
            "Habitat's measures (n/a: records made before they were recorded).", "",
            *_table(head, body)]


def to_markdown(table: Table, paper: dict | None = None, order: list[str] | None = None) -> str:
    rows = order_rows(table.rows, order)
    lines = ["# Results table", "",
             f"Sweep: `{display_path(table.sweep_dir)}`. Every row's episodes aggregated twice: "
             "as the paper's authors do, beside the paper's numbers, and as per-episode means.",
             ""]
    if any(r.config.get("precision", "fp32") not in ("fp32", "unrecorded") for r in rows):
        lines += ["Rows labelled `precision=bf16` decided in bf16 (an opt-in, native on AMX / "
                  "AVX-512 BF16 CPUs) and are kept apart from fp32 rows, which every CPU "
                  "reproduces (`scripts/verify_records.py`); only fp32 rows stand beside the "
                  "paper's.", ""]
    lines += _authors_section(rows, paper)
    if rows:
        lines += _means_section(rows, paper)
        lines += outcomes_markdown(rows, lambda r: row_name(paper, r))
    gaps = detector_gaps(table, paper)
    if gaps:
        lines += ["", "## Ground-truth vs noisy perception", "",
                  "| Agent | β | Split | Success gt (%) | Success noisy (%) | Gap (pp) | "
                  "Paper gap (pp) | SPL gap |", "|---|---|---|---|---|---|---|---|"]
        for g in gaps:
            paper_gap = g["paper_success_gap"]
            lines.append(
                f"| {display_name(paper, g['agent'])} | {_fmt_beta(g['beta'])} | {g['split']} | "
                f"{g['success_gt']:.1f} | {g['success_noisy']:.1f} ({g['noisy_detector']}) | "
                f"{g['success_gap']:+.1f} | "
                f"{'n/a' if paper_gap is None else f'{paper_gap:+.1f}'} | {g['spl_gap']:+.3f} |")
    pairs = paired_rows(table, paper, order)
    if pairs:
        lines += ["", "## Paired differences in success (same episodes)", "",
                  "A minus B on the episodes both rows ran; 95% interval: Newcombe's score "
                  "interval for paired proportions; p: exact McNemar test on the discordant "
                  "episodes.", "",
                  "| A | B | Split | Episodes | Success A (%) | Success B (%) | A - B (pp) | "
                  "95% interval (pp) | A only / B only | McNemar p |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for a, b, d in pairs:
            lines.append(
                f"| {row_name(paper, a)} | {row_name(paper, b)} | {a.split} | {d.n} | "
                f"{100 * d.success_a:.1f} | {100 * d.success_b:.1f} | {100 * d.diff:+.1f} | "
                f"[{100 * d.lo:+.1f}, {100 * d.hi:+.1f}] | {d.a_only} / {d.b_only} | "
                f"{d.p_mcnemar:.3g} |")
    claims = claims_markdown(table, paper)
    if claims:
        lines += ["", *claims]
    if table.failed:
        lines += ["", "## Failed jobs", ""]
        lines += [f"- `{r.path.relative_to(table.sweep_dir)}`: {r.error} "
                  f"({len(r.records)} episodes recorded)" for r in table.failed]
    if table.corrupt:
        lines += ["", "## Corrupt lines (skipped)", ""]
        lines += [f"- `{r.path.relative_to(table.sweep_dir)}/episodes.jsonl`: line(s) "
                  f"{', '.join(map(str, r.corrupt_lines))}" for r in table.corrupt]
    mixed = [r for r in rows if len(r.code_hashes) > 1 or r.input_changes]
    if mixed:
        lines += ["", "## Rows that mix code or inputs (runner.accept_code_change=true)", ""]
        for r in mixed:
            parts = []
            if len(r.code_hashes) > 1:
                parts.append(f"code_hash {', '.join(sorted(r.code_hashes))}")
            if r.input_changes:
                parts.append(f"inputs: {'; '.join(r.input_changes)}")
            lines.append(f"- {row_name(paper, r)} ({r.split}): {' | '.join(parts)}")
    dup = [r for r in rows if r.duplicates]
    if dup:
        lines += ["", "## Duplicate episodes (counted once)", ""]
        lines += [f"- {display_name(paper, r.agent)} β={_fmt_beta(r.beta)} {r.detector}: "
                  f"{r.duplicates}" for r in dup]
    return "\n".join(lines) + "\n"


def to_csv(table: Table, paper: dict | None = None, order: list[str] | None = None) -> str:
    fields = ["agent", "name", "beta", "detector", "split", "episodes", "status", "variant"]
    for k, _, _, _ in (*COLUMNS, *HABITAT_COLUMNS):
        fields += [f"{k}_mean", f"{k}_ci95"]
    # the authors' aggregates (SPL over all episodes is spl_mean)
    fields += ["success_wilson_lo", "success_wilson_hi"] + [f"{k}_sum_ratio" for k in RATIOS]
    fields += [f"paper_{k}" for k, _, _, _ in COLUMNS] + OUTCOME_CSV_FIELDS
    fields += ["duplicates", "run_dirs", "code_hashes", "input_changes"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()

    def num(v: float) -> str:
        return "" if math.isnan(v) else f"{v:.6g}"

    for r in order_rows(table.rows, order):
        p = paper_lookup(paper, r)
        rec = {"agent": r.agent, "name": display_name(paper, r.agent),
               "beta": "" if r.beta is None else f"{r.beta:g}", "detector": r.detector,
               "split": r.split, "episodes": len(r.episodes),
               "status": r.status, "variant": r.label, "duplicates": r.duplicates,
               "run_dirs": ";".join(r.run_dirs), "code_hashes": ";".join(sorted(r.code_hashes)),
               "input_changes": ";".join(r.input_changes), **outcome_csv(r.episodes)}
        for k, _, s, _ in COLUMNS:
            m, h = r.metric(k, s)
            rec[f"{k}_mean"], rec[f"{k}_ci95"] = num(m), num(h)
            rec[f"paper_{k}"] = f"{p[k]:g}" if k in p else "n/a"
        for k, _, s, _ in HABITAT_COLUMNS:
            rec[f"{k}_mean"], rec[f"{k}_ci95"] = (num(v) for v in r.metric(k, s))
        lo, hi = r.wilson()
        rec["success_wilson_lo"], rec["success_wilson_hi"] = num(100 * lo), num(100 * hi)
        for k in RATIOS:
            rec[f"{k}_sum_ratio"] = num(r.authors(k))
        w.writerow(rec)
    listed = {d for r in table.rows for d in r.run_dirs}
    for run in table.failed:  # failed jobs without any episode still get a line
        rel = str(run.path.relative_to(table.sweep_dir))
        if rel not in listed:
            w.writerow({"agent": "?", "name": rel, "episodes": 0, "status": "failed",
                        "run_dirs": rel})
    return buf.getvalue()


def plot_curves(table: Table, path: str | Path, paper: dict | None = None,
                order: list[str] | None = None) -> None:
    """Cumulative explored and checked area vs step per row (the paper's Figure 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in order_rows(table.rows, order) if r.episodes]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    # one colour per (agent, beta, variant), ground-truth perception dashed in the same colour;
    # beyond ten the colours repeat with a marker each (tab20's light/dark pairs look alike)
    pairs = list(dict.fromkeys((r.agent, r.beta, r.label) for r in rows))
    cmap = plt.get_cmap("tab10")
    markers = (None, "o", "s", "^", "D", "v")
    for r in rows:
        k = pairs.index((r.agent, r.beta, r.label))
        color, marker = cmap(k % 10), markers[(k // 10) % len(markers)]
        label = f"{display_name(paper, r.agent)}"
        if r.beta is not None:
            label += f" β={_fmt_beta(r.beta)}"
        label += f" [{r.detector}]" + (f" {r.split}" if len({x.split for x in rows}) > 1 else "")
        if r.label:  # a variant: what sets it apart
            label += f" ({r.label[:40]})"
        style = "--" if r.detector == GT_DETECTOR else "-"
        for ax, key in zip(axes, ("explored_curve", "checked_curve"), strict=True):
            c = r.curve(key)
            ax.plot(np.arange(len(c)), c, style, color=color, lw=1.5, marker=marker,
                    markersize=4, markevery=max(1, len(c) // 10),
                    label=f"{label} (n={len(r.episodes)})")
    axes[0].set(title="Explored area", xlabel="step", ylabel="area (m²)")
    axes[1].set(title="Closely checked promising area", xlabel="step", ylabel="area (m²)")
    for ax in axes:
        ax.grid(alpha=0.3)
    if rows:
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside right center", fontsize=8, frameon=False)
    try:
        with atomic_path(path, ".png") as tmp:  # never a half-written curves.png
            fig.savefig(tmp, dpi=120)
    finally:
        plt.close(fig)


# -- files ---------------------------------------------------------------------------------------
def write_table(sweep_dir: str | Path, output_dir: str | Path | None = None, *,
                paper: dict | None = None, plot: bool = True,
                accept_code_change: bool = False) -> dict:
    """Build the table of ``sweep_dir`` and write ``table.md``, ``table.csv``, ``curves.png``,
    ``detector_gap.json`` and (when the sweep holds a row that a claim of ``paper`` names)
    ``claims.json`` into ``output_dir`` (default: the sweep dir), each atomically."""
    import logging

    log = logging.getLogger(__name__)
    paper = paper or {}
    sweep_dir = Path(sweep_dir)
    out = Path(output_dir) if output_dir else sweep_dir
    table = build_table(sweep_dir, legacy_beta_free=list(paper.get("legacy_beta_free") or []),
                        accept_code_change=accept_code_change)
    order = list(paper.get("order") or [])
    out.mkdir(parents=True, exist_ok=True)
    files = {"table.md": to_markdown(table, paper, order), "table.csv": to_csv(table, paper, order),
             "detector_gap.json": json.dumps(detector_gaps(table, paper), indent=1)}
    if touches(table, paper):
        files["claims.json"] = json.dumps(check_claims(table, paper), indent=1,
                                          ensure_ascii=False) + "\n"
    if plot:  # first: a plot that fails leaves the earlier table's files together, unmixed
        plot_curves(table, out / "curves.png", paper, order)
    for name, text in files.items():
        write_text_atomic(out / name, text)
    for run in table.failed:
        log.warning("failed job %s: %s", run.path, run.error)
    for run in table.corrupt:
        log.warning("%s/episodes.jsonl: skipped corrupt line(s) %s", run.path, run.corrupt_lines)
    log.info("results table of %d rows (%d failed jobs) written to %s",
             len(table.rows), len(table.failed), out / "table.md")
    return {
        "rows": len(table.rows),
        "episodes": sum(len(r.episodes) for r in table.rows),
        "failed": [str(r.path) for r in table.failed],
        "corrupt": {str(r.path): r.corrupt_lines for r in table.corrupt},
        "output_dir": str(out),
    }
