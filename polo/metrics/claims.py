"""The paper's claims, checked on our episodes: claim definitions in, verdicts out.

A claim is data (the ``claims`` list of ``conf/table/paper.yaml``)::

    - id: C4
      claim: POLoNet beats POLo-R.           # the paper's claim, in words
      test: greater                          # greater | highest | increasing
      rows: [{agent: polonet, beta: 5.0}, {agent: polo_r, beta: 5.0}]
      rank: {row: {...}, metrics: [spl, cp_d], among: [{...}, ...]}   # optional, reported only

Rows are specs ``{agent, beta, detector}`` (beta null or absent for agents without one, detector
absent for the noisy DETIC-like one), looked up among the test-split rows with the paper's
settings. Each test compares success on the episodes both rows ran (polo.metrics.paired: the
difference with Newcombe's 95% interval and the exact McNemar p), row A minus row B:

* ``greater``: rows [A, B]; A's success is above B's.
* ``highest``: rows [S, R1, R2, ...]; S's success is above every R's.
* ``increasing``: rows [R1, R2, ...]; success rises along the list: every later row is compared
  with every earlier one, and each step (R2 - R1, R3 - R2, ...) must be significant to hold.

A difference is significant when McNemar's p < :data:`ALPHA`. The verdict (:func:`verdict`):

* "does not hold": some difference is significant against the claim. This is decided even when
  other rows are missing (no missing row can undo it);
* "not testable: rows missing: ...": otherwise, when a row the claim names is absent (or two rows
  share no episode);
* "holds": every difference the claim needs is significant in its direction;
* "not separable at n=N": otherwise (N: the fewest common episodes among the differences).

``rank`` places ``row`` (default: the claim's first row) among ``among`` (default: the claim's
rows) on aggregates as the paper's authors compute them (success, SPL, E/D and CP/D as ratios of
sums). Ranks carry no test and never enter the verdict; the paper's numbers are shown beside ours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from polo.errors import ConfigError
from polo.metrics.paired import PairedDiff
from polo.metrics.table import (
    AUTHORS,
    AUTHORS_HEAD,
    Table,
    authors_cells,
    paper_numbers,
    row_name,
    spec_name,
)

ALPHA = 0.05
SPLIT = "test"  # the split the paper's claims are checked on
TESTS = ("greater", "highest", "increasing")
CLAIM_KEYS = ("id", "claim", "test", "rows", "rank")
RANK_KEYS = ("row", "metrics", "among")
SPEC_KEYS = ("agent", "beta", "detector")
RANK_METRICS = tuple(k for k, _ in AUTHORS)
KEY = "runner.paper.claims"


@dataclass(frozen=True)
class Claim:
    id: str
    text: str
    test: str
    rows: tuple[dict, ...]
    rank: dict | None = None

    def comparisons(self) -> list[tuple[int, int, bool]]:
        """(i, j, needed): row i's success should be above row j's; the claim holds only when
        every ``needed`` difference is significant."""
        n = len(self.rows)
        if self.test == "greater":
            return [(0, 1, True)]
        if self.test == "highest":
            return [(0, j, True) for j in range(1, n)]
        steps = [(j, i, j == i + 1) for i in range(n) for j in range(i + 1, n)]
        return sorted(steps, key=lambda c: (c[0] - c[1], c[1]))

    def describe(self, name) -> str:
        """The test in words; ``name`` maps a row spec to its name."""
        names = [name(s) for s in self.rows]
        if self.test == "greater":
            return f"success of {names[0]} above {names[1]}"
        if self.test == "highest":
            return f"success of {names[0]} above each of the other {len(names) - 1} rows"
        return "success rising along " + " < ".join(names)


def _spec(node, where: str) -> dict:
    if not isinstance(node, dict) or "agent" not in node:
        raise ConfigError(KEY, f"{where}: expected a row {{agent, beta, detector}}, got {node!r}")
    unknown = sorted(set(node) - set(SPEC_KEYS))
    if unknown:
        raise ConfigError(KEY, f"{where}: unknown key(s) {unknown}; known: {list(SPEC_KEYS)}")
    return dict(node)


def parse_claims(nodes) -> list[Claim]:
    """The claims of a config list, checked (ConfigError naming the claim otherwise)."""
    out = []
    for i, node in enumerate(nodes or []):
        if not isinstance(node, dict):
            raise ConfigError(KEY, f"[{i}]: expected a mapping, got {node!r}")
        cid = str(node.get("id", f"[{i}]"))
        unknown = sorted(set(node) - set(CLAIM_KEYS))
        if unknown:
            raise ConfigError(KEY, f"{cid}: unknown key(s) {unknown}; known: {list(CLAIM_KEYS)}")
        test = node.get("test")
        if test not in TESTS:
            raise ConfigError(KEY, f"{cid}: test {test!r} is not one of {list(TESTS)}")
        rows = tuple(_spec(r, f"{cid}.rows") for r in node.get("rows") or [])
        if (test == "greater" and len(rows) != 2) or len(rows) < 2:
            raise ConfigError(KEY, f"{cid}: test {test} needs "
                              f"{'2' if test == 'greater' else 'at least 2'} rows, got {len(rows)}")
        rank = node.get("rank")
        if rank is not None:
            if not isinstance(rank, dict) or set(rank) - set(RANK_KEYS):
                raise ConfigError(KEY, f"{cid}.rank: expected a mapping of {list(RANK_KEYS)}")
            bad = sorted(set(rank.get("metrics") or []) - set(RANK_METRICS))
            if bad or not rank.get("metrics"):
                raise ConfigError(KEY, f"{cid}.rank.metrics: {bad or 'none'}; known: "
                                  f"{list(RANK_METRICS)}")
            rank = {"row": _spec(rank.get("row", rows[0]), f"{cid}.rank.row"),
                    "metrics": list(rank["metrics"]),
                    "among": [_spec(r, f"{cid}.rank.among") for r in rank.get("among") or rows]}
        out.append(Claim(cid, str(node.get("claim", "")), test, rows, rank))
    return out


def significant(d: PairedDiff, alpha: float = ALPHA) -> bool:
    return d.n > 0 and d.diff != 0 and d.p_mcnemar < alpha


def verdict(diffs: list[tuple[PairedDiff | None, bool]], untestable: list[str],
            alpha: float = ALPHA) -> str:
    """The verdict of a claim from its differences ``(difference or None if not tested,
    needed)``, each oriented so that the claim predicts a positive one, and the reasons some
    could not be tested (see the module docstring)."""
    tested = [(d, need) for d, need in diffs if d is not None and d.n]
    if any(significant(d, alpha) and d.diff < 0 for d, _ in tested):
        return "does not hold"
    if untestable or not tested:
        return "not testable: " + ("; ".join(untestable) or "no common episodes")
    if all(significant(d, alpha) and d.diff > 0 for d, need in tested if need):
        return "holds"
    return f"not separable at n={min(d.n for d, _ in tested)}"


def _num(v: float | None, scale: float = 1.0):
    return None if v is None or math.isnan(v) else v * scale


def _ranks(claim: Claim, table: Table, paper: dict | None) -> list[dict]:
    if not claim.rank:
        return []
    ranked = claim.rank["row"]
    row = table.find(ranked, SPLIT)
    among = [] if row is None else [row]  # the ranked row counts among them in any case
    missing = []
    for spec in claim.rank["among"]:
        r = table.find(spec, SPLIT)
        if r is None:
            missing.append(spec_name(paper, spec))
        elif r not in among:
            among.append(r)
    out = []
    for metric in claim.rank["metrics"]:
        values = [(r, r.authors(metric)) for r in among if not math.isnan(r.authors(metric))]
        entry = {"metric": metric, "row": spec_name(paper, ranked), "missing": missing,
                 "of": len(values), "value": None, "rank": None, "best": None, "best_value": None,
                 "paper_rank": None, "paper_of": None}
        if row is not None and not math.isnan(row.authors(metric)):
            value = row.authors(metric)
            best = max(values, key=lambda rv: rv[1])
            entry.update(value=value, rank=1 + sum(v > value for _, v in values),
                         best=row_name(paper, best[0]), best_value=best[1])
        papers = [paper_numbers(paper, s).get(metric) for s in claim.rank["among"]]
        mine = paper_numbers(paper, ranked).get(metric)
        if mine is not None and all(v is not None for v in papers):
            entry["paper_rank"] = 1 + sum(v > mine for v in papers)
            entry["paper_of"] = len(papers)
        out.append(entry)
    return out


def _check(table: Table, paper: dict | None) -> list[tuple[dict, list]]:
    """(result, the claim's rows as found: Row or None) for every claim."""
    out = []
    for claim in parse_claims((paper or {}).get("claims")):
        found = [table.find(spec, SPLIT) for spec in claim.rows]
        names = [spec_name(paper, s) for s in claim.rows]
        missing = [n for n, r in zip(names, found, strict=True) if r is None]
        diffs, comparisons, no_common = [], [], []
        for i, j, need in claim.comparisons():
            a, b = found[i], found[j]
            d = a.versus(b) if a is not None and b is not None else None
            if d is not None and not d.n:
                no_common.append(f"{names[i]} / {names[j]}")
                d = None
            diffs.append((d, need))
            if d is not None:
                comparisons.append({
                    "a": names[i], "b": names[j], "needed": need, "n": d.n,
                    "success_a": 100 * d.success_a, "success_b": 100 * d.success_b,
                    "diff_pp": 100 * d.diff, "ci95_pp": [100 * d.lo, 100 * d.hi],
                    "a_only": d.a_only, "b_only": d.b_only, "p_mcnemar": d.p_mcnemar,
                    "significant": significant(d)})
        untestable = ([f"rows missing: {', '.join(missing)}"] if missing else []) + (
            [f"no common episodes: {', '.join(no_common)}"] if no_common else [])
        v = verdict(diffs, untestable)
        rows = []
        for spec, name, r in zip(claim.rows, names, found, strict=True):
            entry = {"row": name, "episodes": 0 if r is None else len(r.episodes),
                     "paper": paper_numbers(paper, spec)}
            for key, _ in AUTHORS:
                entry[key] = None if r is None else _num(r.authors(key),
                                                         100.0 if key == "success" else 1.0)
            entry["success_wilson95"] = None if r is None else [100 * x for x in r.wilson()]
            rows.append(entry)
        result = {"id": claim.id, "claim": claim.text, "test": claim.test,
                  "test_text": claim.describe(lambda s: spec_name(paper, s)), "split": SPLIT,
                  "alpha": ALPHA, "verdict": v, "rows": rows, "comparisons": comparisons,
                  "ranks": _ranks(claim, table, paper)}
        out.append((result, found))
    return out


def check_claims(table: Table, paper: dict | None) -> list[dict]:
    """Every claim of ``paper["claims"]`` checked on the test-split rows of ``table``: its rows
    (our aggregates as the authors compute them, the paper's numbers), its paired differences,
    ranks and verdict, JSON-ready (``claims.json``)."""
    return [result for result, _ in _check(table, paper)]


def _touched(checked: list[tuple[dict, list]]) -> bool:
    return any(r is not None for _, found in checked for r in found)


def touches(table: Table, paper: dict | None) -> bool:
    """Whether ``table`` holds any row a claim names (a sweep of other rows gets no claims)."""
    return _touched(_check(table, paper))


def _ordinal(k: int) -> str:
    return f"{k}{'th' if 10 <= k % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(k % 10, 'th')}"


METRIC_NAMES = {"success": "Success", "spl": "SPL", "e_d": "E/D (Σ/Σ)", "cp_d": "CP/D (Σ/Σ)"}
DECIMALS = {"success": 1, "spl": 3, "e_d": 2, "cp_d": 3}


def _rank_line(r: dict) -> str:
    name, d = METRIC_NAMES[r["metric"]], DECIMALS[r["metric"]]
    scale = 100.0 if r["metric"] == "success" else 1.0
    if r["rank"] is None:
        text = f"{name} rank: not known ({r['row']} missing)"
    else:
        text = (f"{name} rank: {r['row']} is {_ordinal(r['rank'])} of {r['of']} rows "
                f"({scale * r['value']:.{d}f}; highest: {r['best']}, "
                f"{scale * r['best_value']:.{d}f})")
        if r["missing"]:
            text += f"; missing: {', '.join(r['missing'])}"
    if r["paper_rank"] is not None:
        text += f"; in the paper {_ordinal(r['paper_rank'])} of {r['paper_of']}"
    return f"- {text}."


def claims_markdown(table: Table, paper: dict | None) -> list[str]:
    """The "Claims" section of table.md ([] when the table holds no row that a claim names)."""
    checked = _check(table, paper)
    if not _touched(checked):
        return []
    lines = ["## Claims", "",
             f"The paper's claims, checked on our {SPLIT} split (their definitions: `claims` in "
             "conf/table/paper.yaml). A verdict rests on paired differences in success on the "
             "episodes both rows ran (A - B, Newcombe's 95% interval, exact McNemar p; "
             f"significant: p < {ALPHA:g}): **holds** when every difference the claim needs is "
             "significant in its direction; **does not hold** when one is significant against "
             "it (decided even when other rows are missing); **not separable at n=N** "
             "otherwise; **not testable** when a row it names is absent. Ranks on the other "
             "aggregates (as the paper's authors compute them) are evidence without a test and "
             "never enter the verdict.", "",
             "| Claim | Test | Verdict |", "|---|---|---|"]
    lines += [f"| {c['id']}: {c['claim']} | {c['test_text']} | {c['verdict']} |"
              for c, _ in checked]
    for c, found in checked:
        lines += ["", f"### {c['id']}: {c['claim']}", "",
                  f"Test: {c['test_text']}. Verdict: **{c['verdict']}**.", "",
                  "| Row | Episodes | " + " | ".join(AUTHORS_HEAD) + " |",
                  "|" + "---|" * (2 + len(AUTHORS_HEAD))]
        for entry, r in zip(c["rows"], found, strict=True):
            lines.append(f"| {entry['row']} | {entry['episodes'] or 'missing'} | "
                         + " | ".join(authors_cells(r, entry["paper"])) + " |")
        lines.append("")
        for d in c["comparisons"]:
            lines.append(
                f"- {d['a']} - {d['b']}: {d['diff_pp']:+.1f} pp "
                f"[{d['ci95_pp'][0]:+.1f}, {d['ci95_pp'][1]:+.1f}], "
                f"{d['a_only']} / {d['b_only']} episodes won / lost, McNemar p = "
                f"{d['p_mcnemar']:.3g} (n = {d['n']})"
                + (": significant" if d["significant"] else "")
                + ("" if d["needed"] else " (can refute the claim; not needed for it to hold)")
                + ".")
        lines += [_rank_line(r) for r in c["ranks"]]
    return lines
