"""The stall ablation's table: each search-protocol arm against the baseline arm, paired on the
same episodes, per agent and detector (``experiment=stall_ablation``, docs/search.md).

Records carry their arm (``runner.labels.arm``); rows are (agent, detector, arm). For every arm:
episodes, success and its paired difference to the baseline (Newcombe 95% interval, exact McNemar
p), stalled episodes and their paired difference, timeouts, SPL, E/D (ratio of sums) and the mean
explored area at step 500.
"""

from __future__ import annotations

import math
from collections import defaultdict

from polo.metrics.paired import paired_difference
from polo.metrics.search import EXHAUSTED_FRACTION, search_metrics
from polo.metrics.sightings import FAILURE_KINDS, failure_kind

ARM_ORDER = ("baseline", "passage", "look", "checked", "elevation", "wide", "replan", "combined",
             "nav", "hold", "nav_hold", "nav_hold_elev",
             "nav_hold_guard", "v2", "fine", "nav_hold_guard_fine", "v3", "fbe_v3", "seen", "v4",
             "net_v4", "fbe_v4", "spent", "v5", "net_v5",
             "coarse_fine", "v6", "net_v6", "fbe_v6", "rejected_stop", "v7", "net_v7", "fbe_v7",
             "in_view", "success_any", "v8", "net_v8", "fbe_v8",
             "relabelled", "net6_v6", "net6_v8")


def _group(records: list[dict]) -> dict[tuple[str, str], dict[str, dict[str, dict]]]:
    """(agent, detector) -> arm -> episode id -> record (the first of duplicates)."""
    out: dict = defaultdict(lambda: defaultdict(dict))
    for r in records:
        arm = r.get("arm")
        if arm is None:
            continue
        out[(str(r.get("agent")), str(r.get("detector")))][str(arm)].setdefault(
            r["episode_id"], r)
    return out


def _arm_key(arm: str):
    return (ARM_ORDER.index(arm) if arm in ARM_ORDER else len(ARM_ORDER), arm)


def ablation_rows(records: list[dict], baseline: str = "baseline") -> list[dict]:
    """One dict per (agent, detector, arm), on the episodes every arm of its group ran.
    ``baseline`` names the arm the others are paired against; a comma-separated list names one
    per group (the first of them the group ran: e.g. ``v9,net6_v9`` when POLo-R's and POLoNet's
    baseline arms carry different labels)."""
    names = baseline_arms(baseline)
    rows = []
    for (agent, det), arms in sorted(_group(records).items()):
        common = set.intersection(*(set(a) for a in arms.values()))
        base_arm = next((n for n in names if n in arms), names[0])
        base = arms.get(base_arm)
        for arm in sorted(arms, key=_arm_key):
            recs = [arms[arm][e] for e in sorted(common)]
            m = [search_metrics(r) for r in recs]
            succ = {r["episode_id"]: float(r["success"]) for r in recs}
            stall = {r["episode_id"]: float(x["stalled"]) for r, x in zip(recs, m, strict=True)}
            row = {"agent": agent, "detector": det, "arm": arm, "n": len(recs),
                   "success": sum(succ.values()) / max(len(recs), 1),
                   "stalled": int(sum(stall.values())),
                   "trapped": sum(x["stall_kind"] == "trapped" for x in m),
                   "exhausted": sum(x["stall_kind"] == "exhausted" for x in m),
                   "timeout": sum(x["outcome"] == "timeout" for x in m),
                   "spl": sum(float(r["spl"]) for r in recs) / max(len(recs), 1),
                   "e_d": (sum(float(r["explored_area"]) for r in recs)
                           / max(sum(float(r["path_length"]) for r in recs), 1e-9)),
                   "explored_at_500": sum(x["explored_at_500"] for x in m) / max(len(m), 1)}
            kinds = [failure_kind(r) for r in recs if float(r["success"]) < 1.0]
            if kinds and all("goal_view_frames" in r for r in recs):
                row["failures"] = {k: kinds.count(k) for k in FAILURE_KINDS}
            if base is not None and arm != base_arm:
                b = [base[e] for e in sorted(common)]
                row["vs_success"] = paired_difference(
                    succ, {r["episode_id"]: float(r["success"]) for r in b})
                row["vs_stalled"] = paired_difference(
                    stall, {r["episode_id"]: float(search_metrics(r)["stalled"]) for r in b})
            rows.append(row)
    return rows


def baseline_arms(baseline: str) -> list[str]:
    """The arm names of a ``baseline`` argument (one, or a comma-separated list)."""
    return [n.strip() for n in baseline.split(",") if n.strip()] or ["baseline"]


def ablation_markdown(rows: list[dict], title: str = "Stall ablation",
                      baseline: str = "baseline") -> str:
    named = " / ".join(f"`{n}`" for n in baseline_arms(baseline))
    lines = [f"# {title}", "",
             f"Each arm against the {named} arm (its protocol: the README beside this "
             "file) on the same episodes: success "
             "and stalled episodes (a stretch of >= 300 steps gaining < 1 m² explored area), "
             "paired differences with Newcombe 95% intervals and exact McNemar p; E/D is the "
             "ratio of sums (m² per m). Failures (records with goal sightings): the goal never in "
             "view / never within 1.5 m / seen within 1.5 m but never detected / detected and "
             "still failed (polo.metrics.sightings). Stalled (trapped / exhausted), where the "
             "records carry the house's floor area: a stall that began with less than "
             f"{100 * EXHAUSTED_FRACTION:.0f}% of the floor explored / with at least that much "
             "(polo.metrics.search.stall_kind).", "",
             "| Agent | Detector | Arm | n | Success % | Δ success (pp) [95%] | p | Stalled | "
             "Δ stalled (pp) | p | Timeouts | SPL | E/D | Explored @500 (m²) | "
             "Failures: unseen / not close / missed / detected |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def d(p):
        if p is None:
            return "-", "-"
        if math.isnan(p.diff):
            return "n/a", "n/a"
        return (f"{100 * p.diff:+.1f} [{100 * p.lo:+.1f}, {100 * p.hi:+.1f}]",
                f"{p.p_mcnemar:.3g}")

    for r in rows:
        ds, ps = d(r.get("vs_success"))
        dt, pt = d(r.get("vs_stalled"))
        f = r.get("failures")
        fk = " / ".join(str(f[k]) for k in FAILURE_KINDS) if f else "-"
        st = str(r["stalled"])
        if r.get("trapped", 0) + r.get("exhausted", 0):
            st += f" ({r['trapped']} / {r['exhausted']})"
        lines.append(f"| {r['agent']} | {r['detector']} | {r['arm']} | {r['n']} | "
                     f"{100 * r['success']:.1f} | {ds} | {ps} | {st} | {dt} | {pt} | "
                     f"{r['timeout']} | {r['spl']:.3f} | {r['e_d']:.2f} | "
                     f"{r['explored_at_500']:.1f} | {fk} |")
    return "\n".join(lines) + "\n"


def with_floor_areas(records: list[dict], floor_area) -> list[dict]:
    """``records`` with a missing ``floor_area`` (records from before the field) set to
    ``floor_area(house_seed)`` (a simulator's :meth:`floor_area`: the house's ground truth, so
    the stall kinds of older records can be told); records that carry one are kept as they are."""
    areas = {s: float(floor_area(s)) for s in sorted(
        {int(r["house_seed"]) for r in records if r.get("floor_area") is None})}
    return [r if r.get("floor_area") is not None
            else {**r, "floor_area": areas[int(r["house_seed"])]} for r in records]


def rejudged(records: list[dict], succeeded, arm: str, success_cells: str) -> list[dict]:
    """The records of one arm judged again by another success rule, as arm ``arm``: for the
    options that change only where a STOP counts (``sim.success_cells``), the same runs give
    both arms' numbers. ``succeeded(record) -> bool`` is the new rule (called for records that
    STOPped); success, SPL, outcome and failure kind follow it, ``judged`` says what was done."""
    from polo.metrics.episode import spl
    from polo.metrics.search import outcome
    from polo.metrics.sightings import failure_kind

    out = []
    for r in records:
        ok = bool(r.get("called_stop")) and bool(succeeded(r))
        new = {**r, "success": float(ok), "arm": arm,
               "spl": spl(ok, float(r["shortest_path"]), float(r["path_length"])),
               "judged": {"from_arm": r.get("arm"), "success_cells": success_cells}}
        new["outcome"] = outcome(new)
        new["failure_kind"] = failure_kind(new)
        out.append(new)
    return out


def publish(records: list[dict], out_dir) -> list[tuple[str, int]]:
    """Write ``records`` (those with an arm) as ``out_dir/episodes_<agent>_<detector>_<arm>
    .jsonl.gz``, merged with an existing archive (the newer record of an episode wins), sorted by
    episode id (:func:`polo.results.write_records`: the same records give the same bytes)."""
    from pathlib import Path

    from polo.results import read_records, write_records

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for (agent, det), arms in sorted(_group(records).items()):
        for arm, recs in sorted(arms.items()):
            path = out_dir / f"episodes_{agent}_{det}_{arm}.jsonl.gz"
            merged = {r["episode_id"]: r for r in read_records(path)} if path.exists() else {}
            merged.update(recs)
            write_records(path, [merged[k] for k in sorted(merged)])
            written.append((str(path), len(merged)))
    return written


def _row_stats(recs: list[dict]) -> dict:
    n = len(recs)
    path = sum(r["path_length"] for r in recs)
    return {"n": n, "success": 100 * sum(r["success"] for r in recs) / n,
            "stalled": sum(bool(r.get("stalled")) for r in recs),
            "spl": sum(r["spl"] for r in recs) / n,
            "e_d": sum(r["explored_area"] for r in recs) / path if path else 0.0}


def old_new_markdown(new: dict[str, list[dict]], old: dict[str, list[dict]]) -> str:
    """A markdown table: each row of ``new`` (row name -> records) against the same row of
    ``old`` on their common episodes: success, the paired difference (Newcombe 95% interval,
    won / lost, exact McNemar p), stalled episodes, SPL and E/D (ratio of sums). Records made
    before the stall fields get them from their curves."""
    from polo.metrics.paired import paired_difference
    from polo.metrics.search import search_metrics

    lines = ["| row | episodes | success new / old % | new - old (pp) [95%], won / lost, McNemar p"
             " | stalled new / old | SPL new / old | E/D new / old |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for row in sorted(set(new) & set(old)):
        ids = {r["episode_id"] for r in new[row]} & {r["episode_id"] for r in old[row]}
        if not ids:
            continue
        a_recs, b_recs = ([{**r, **({} if "stalled" in r else search_metrics(r))}
                           for r in recs if r["episode_id"] in ids]
                          for recs in (new[row], old[row]))
        d = paired_difference({r["episode_id"]: r["success"] for r in a_recs},
                              {r["episode_id"]: r["success"] for r in b_recs})
        a, b = _row_stats(a_recs), _row_stats(b_recs)
        lines.append(f"| {row} | {d.n} | {a['success']:.1f} / {b['success']:.1f} | "
                     f"{100 * d.diff:+.1f} [{100 * d.lo:+.1f}, {100 * d.hi:+.1f}], {d.a_only} / "
                     f"{d.b_only}, p {d.p_mcnemar:.2g} | {a['stalled']} / {b['stalled']} | "
                     f"{a['spl']:.3f} / {b['spl']:.3f} | {a['e_d']:.2f} / {b['e_d']:.2f} |")
    return "\n".join(lines) + "\n"
