"""How a search went, beyond Success / SPL: its outcome, whether it stalled, how fast it explored.

From one episode's record (``explored_curve``, ``success``, ``called_stop``, ``stop_reason``,
``shortest_path``), so the table derives them for records written before they were recorded:

* ``outcome``: ``success``; ``wrong_stop`` (STOP on a believed find away from the goal);
  ``gave_up`` (STOP because nothing was left to explore); ``timeout`` (the step budget ran out).
  A failed STOP of a record without ``stop_reason`` counts as ``wrong_stop``.
* ``longest_no_gain``: the longest stretch of steps in which the explored area grew by less than
  :data:`STALL_GAIN` (1 m^2); the episode *stalled* when it is at least :data:`STALL_STEPS` (300).
* ``stall_kind`` of a stalled episode with ``floor_area`` (the house's floor, m^2): ``trapped``
  when the stall began with less than :data:`EXHAUSTED_FRACTION` of the floor explored (the
  search stopped reaching new space), ``exhausted`` when it began with at least that much (the
  house was seen and the agent searches it again: a goal in view that the detector missed, or a
  false detection); ``None`` otherwise (records without ``floor_area`` do not say).
* ``explored_at_<t>``: explored area (m^2) at steps 250, 500 and 1000 (the last value held after
  an early STOP).
* success by the goal's geodesic distance from the start, in :data:`DISTANCE_BINS`.
"""

from __future__ import annotations

import math

import numpy as np

STALL_GAIN = 1.0  # m^2: less new explored area than this is no gain
STALL_STEPS = 300  # a no-gain stretch this long is a stall
EXHAUSTED_FRACTION = 0.85  # a stall that began with this much of the floor explored: exhausted
AREA_STEPS = (250, 500, 1000)
DISTANCE_BINS = (0.0, 6.0, 10.0, 14.0, math.inf)  # m, geodesic start-goal distance
OUTCOMES = ("success", "wrong_stop", "gave_up", "timeout")
# the agent's mode at its STOP (AgentInfo.mode) -> why it stopped
STOP_REASONS = {"stop": "found", "done": "nothing_left"}


def _no_gain_runs(curve, gain: float) -> np.ndarray:
    """Per step i, how many steps follow it gaining less than ``gain`` (empty under 2 steps)."""
    c = np.maximum.accumulate(np.asarray(curve, dtype=float))
    if c.size < 2:
        return np.zeros(0, np.int64)
    last = np.searchsorted(c, c + gain - 1e-12, side="left") - 1  # last j with c[j] < c[i]+gain
    return last - np.arange(c.size)


def longest_no_gain(curve, gain: float = STALL_GAIN) -> int:
    """Steps of the longest stretch of ``curve`` (explored area per step, non-decreasing) that
    gains less than ``gain``: max over i of j - i with curve[j] - curve[i] < gain."""
    runs = _no_gain_runs(curve, gain)
    return int(runs.max()) if runs.size else 0


def stall_start(curve, gain: float = STALL_GAIN) -> int:
    """The step at which ``curve``'s longest no-gain stretch (:func:`longest_no_gain`) begins."""
    runs = _no_gain_runs(curve, gain)
    return int(np.argmax(runs)) if runs.size else 0


def stall_kind(record: dict, longest: int | None = None) -> str | None:
    """``trapped`` / ``exhausted`` for a stalled record with ``floor_area``, else None."""
    curve = record.get("explored_curve") or []
    floor = record.get("floor_area")
    longest = longest_no_gain(curve) if longest is None else longest
    if longest < STALL_STEPS or not floor:
        return None
    at = float(np.maximum.accumulate(np.asarray(curve, dtype=float))[stall_start(curve)])
    return "exhausted" if at >= EXHAUSTED_FRACTION * float(floor) else "trapped"


def explored_at(curve, step: int) -> float:
    """Explored area at ``step`` (the last value held after the episode ended)."""
    if not curve:
        return 0.0
    return float(curve[min(step, len(curve) - 1)])


def stop_reason(mode: str | None) -> str:
    """Why an agent stopped, from its mode at the STOP step (``policy`` for agents without one)."""
    return STOP_REASONS.get(str(mode), "policy")


def outcome(record: dict) -> str:
    """One of :data:`OUTCOMES` for a record."""
    if float(record.get("success", 0.0)) >= 1.0:
        return "success"
    if not record.get("called_stop"):
        return "timeout"
    return "gave_up" if record.get("stop_reason") == "nothing_left" else "wrong_stop"


def distance_bin(d: float) -> str:
    """``0-6``, ``6-10``, ``10-14`` or ``14+`` (m)."""
    for lo, hi in zip(DISTANCE_BINS, DISTANCE_BINS[1:], strict=False):
        if lo <= d < hi:
            return f"{lo:g}-{hi:g}" if math.isfinite(hi) else f"{lo:g}+"
    return "?"


def search_metrics(record: dict) -> dict:
    """The fields this module adds to a record (outcome, stall, explored area at fixed steps)."""
    curve = record.get("explored_curve") or []
    longest = longest_no_gain(curve)
    return {"outcome": outcome(record), "longest_no_gain": longest,
            "stalled": longest >= STALL_STEPS, "stall_kind": stall_kind(record, longest),
            **{f"explored_at_{t}": explored_at(curve, t) for t in AREA_STEPS}}


class SearchMetricsHook:
    """The episode hook that adds :func:`search_metrics` to the record (after the coverage
    hook's curves)."""

    def start(self, ctx) -> None:
        pass

    def step(self, step, percept, action, info) -> None:
        pass

    def end(self, result: dict) -> dict:
        return search_metrics(result)


def summarise(records: list[dict]) -> dict:
    """Counts of every outcome, stalls, mean explored area at the fixed steps, and success by
    distance bin, over ``records`` (metrics derived from each record's own fields)."""
    n = len(records)
    ms = [search_metrics(r) for r in records]
    out: dict = {"n": n, "outcomes": {o: sum(m["outcome"] == o for m in ms) for o in OUTCOMES},
                 "stalled": sum(m["stalled"] for m in ms),
                 **{f"stalled_{k}": sum(m["stall_kind"] == k for m in ms)
                    for k in ("trapped", "exhausted")},
                 "longest_no_gain_median": float(np.median([m["longest_no_gain"] for m in ms]))
                 if ms else float("nan")}
    for t in AREA_STEPS:
        out[f"explored_at_{t}"] = float(np.mean([m[f"explored_at_{t}"] for m in ms])) \
            if ms else float("nan")
    bins: dict = {}
    for r in records:
        d = r.get("shortest_path")
        if d is None:
            continue
        b = bins.setdefault(distance_bin(float(d)), [0, 0])
        b[0] += int(float(r.get("success", 0.0)) >= 1.0)
        b[1] += 1
    order = [distance_bin(lo) for lo in DISTANCE_BINS[:-1]]
    out["success_by_distance"] = {k: {"successes": bins[k][0], "n": bins[k][1]}
                                  for k in order if k in bins}
    return out


def _kinds(s: dict) -> str:
    """`` (trapped t / exhausted e)`` where the records say (``floor_area``), else ``""``."""
    t, e = s.get("stalled_trapped", 0), s.get("stalled_exhausted", 0)
    return f" ({t} trapped / {e} exhausted)" if t + e else ""


def outcomes_markdown(rows, name) -> list[str]:
    """The table's outcome section: one line per row (``rows`` of :mod:`polo.metrics.table`,
    ``name(row)`` its display name)."""
    if not rows:
        return []
    bins = [distance_bin(lo) for lo in DISTANCE_BINS[:-1]]
    lines = ["", "## Outcomes and stalls", "",
             f"Why each episode ended, and whether the search stalled: a stall is a stretch of at "
             f"least {STALL_STEPS} steps gaining less than {STALL_GAIN:g} m² of explored area "
             "(longest no-gain stretch: median steps); where records carry the house's floor "
             f"area, a stall is *trapped* when it began with less than "
             f"{100 * EXHAUSTED_FRACTION:.0f}% of the floor explored, else *exhausted*. "
             "Explored area: mean m² at the step "
             "(held after a STOP). Success by the goal's geodesic distance from the start: "
             "successes / episodes. A failed STOP of a record without its stop reason counts as "
             "a wrong STOP.", "",
             "| Row | n | Success | Wrong STOP | Gave up | Timeout | Stalled | Longest no-gain | "
             + " | ".join(f"Explored @{t}" for t in AREA_STEPS) + " | "
             + " | ".join(f"Success {b} m" for b in bins) + " |",
             "|" + "---|" * (8 + len(AREA_STEPS) + len(bins))]
    for r in rows:
        s = summarise(r.episodes)
        o = s["outcomes"]
        n = max(s["n"], 1)
        by = s["success_by_distance"]
        cells = [name(r), str(s["n"]), *(f"{o[k]} ({100 * o[k] / n:.0f}%)" for k in OUTCOMES),
                 f"{s['stalled']} ({100 * s['stalled'] / n:.0f}%)" + _kinds(s),
                 f"{s['longest_no_gain_median']:.0f}",
                 *(f"{s[f'explored_at_{t}']:.1f}" for t in AREA_STEPS),
                 *(f"{by[b]['successes']} / {by[b]['n']}" if b in by else "-" for b in bins)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def csv_fields(records: list[dict]) -> dict:
    """The outcome columns of a row in the table's CSV."""
    s = summarise(records)
    out = {f"outcome_{k}": s["outcomes"][k] for k in OUTCOMES}
    out["stalled"] = s["stalled"]
    out["stalled_trapped"] = s["stalled_trapped"]
    out["stalled_exhausted"] = s["stalled_exhausted"]
    out["longest_no_gain_median"] = s["longest_no_gain_median"]
    out.update({f"explored_at_{t}": round(s[f"explored_at_{t}"], 4) for t in AREA_STEPS})
    for b, v in s["success_by_distance"].items():
        out[f"success_{b}m"] = f"{v['successes']}/{v['n']}"
    return out


CSV_FIELDS = ([f"outcome_{k}" for k in OUTCOMES]
              + ["stalled", "stalled_trapped", "stalled_exhausted", "longest_no_gain_median"]
              + [f"explored_at_{t}" for t in AREA_STEPS]
              + [f"success_{distance_bin(lo)}m" for lo in DISTANCE_BINS[:-1]])
