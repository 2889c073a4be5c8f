"""Whether the robot ever saw its goal, from how close, and whether the detector fired on it.

:class:`GoalSightingHook` (an :class:`polo.types.EpisodeHook`, on in every evaluation) watches
the goal instances' pixels in each frame and adds to the record:

* ``goal_view_frames``: frames in which a goal instance covered at least one pixel;
* ``goal_first_seen``: the first such step (null if never);
* ``goal_closest_view``: the smallest per-frame median depth (m) of the goal's pixels;
* ``goal_close_views`` / ``goal_close_detected``: frames with the goal in view within
  :data:`CLOSE_VIEW` m, and how many of them the detector fired on (a goal pixel scored at least
  :data:`FIRED_SCORE`);
* ``goal_detected_frames``: frames at any distance the detector fired on the goal;
* ``failure_kind`` of a failed episode: ``never_seen`` (the goal was never in view),
  ``never_close`` (seen, never within CLOSE_VIEW: the search did not go to it), ``missed`` (seen
  close, the detector never fired) or ``detected`` (the detector fired and the agent still
  failed: its map or its stopping); null for a success.

It separates a search failure from a perception failure. It reads ground truth (the goal's
instance ids) for the metrics only; it never changes the episode.
"""

from __future__ import annotations

import numpy as np

CLOSE_VIEW = 1.5  # m: a view this close is one the detector should fire on
FIRED_SCORE = 0.5  # a goal pixel scored at least this counts as a detection
FAILURE_KINDS = ("never_seen", "never_close", "missed", "detected")


def failure_kind(record: dict) -> str | None:
    """One of :data:`FAILURE_KINDS` for a failed record with sighting fields, else None."""
    if float(record.get("success", 0.0)) >= 1.0 or "goal_view_frames" not in record:
        return None
    if record["goal_view_frames"] == 0:
        return "never_seen"
    if record["goal_detected_frames"] > 0:
        return "detected"
    if record["goal_close_views"] == 0:
        return "never_close"
    return "missed"


class GoalSightingHook:
    """Counts the frames that show the goal, how close, and the detector's answer to them."""

    def start(self, ctx) -> None:
        self._ids = np.asarray(ctx.episode.goal_instance_ids, np.int64)
        self._views = self._close = self._close_fired = self._fired = 0
        self._first: int | None = None
        self._closest = float("inf")

    def step(self, step, percept, action, info) -> None:
        obs = percept.obs
        if self._ids.size == 0 or obs.instance_ids is None:
            return
        mask = np.isin(obs.instance_ids, self._ids)
        if not mask.any():
            return
        self._views += 1
        if self._first is None:
            self._first = int(step)
        d = float(np.median(np.asarray(obs.depth)[mask]))
        self._closest = min(self._closest, d)
        det = percept.detection
        fired = det is not None and bool((np.asarray(det.s_goal)[mask] >= FIRED_SCORE).any())
        self._fired += fired
        if d <= CLOSE_VIEW:
            self._close += 1
            self._close_fired += fired

    def end(self, result: dict) -> dict:
        out = {"goal_view_frames": self._views, "goal_first_seen": self._first,
               "goal_closest_view": round(self._closest, 3) if self._views else None,
               "goal_close_views": self._close, "goal_close_detected": self._close_fired,
               "goal_detected_frames": self._fired}
        out["failure_kind"] = failure_kind({**result, **out})
        return out
