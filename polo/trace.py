"""Step trace of an episode (``runner.trace=true``): every exploration goal an agent chose and what
choosing it gave.

One :class:`TraceHook` per run (an :class:`polo.types.EpisodeHook`) writes
``<run dir>/traces/<episode_id>.json.gz`` per episode: a list of *selections*, one per new goal,
each with the step, the robot's pose, the goal, its path cost (m), how it was chosen (``full`` /
``lazy`` scoring, ``fallback`` when no candidate scored above 0, ``frontier`` for FBE) and, for
scorer agents, the chosen cell's exploration and exploitation sums and score; and what followed
until the next selection: the steps it lasted, the voxels the map turned from unknown to known
(``observed``, the realised exploration gain), the metres walked and whether the goal was
reached. ``scripts/trace_calibration.py`` plots predicted against realised gain per scorer.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np

from polo.provenance import display_path
from polo.results import atomic_path, jsonable, write_bytes_atomic


def known_voxels(mapper) -> int:
    """Voxels of ``mapper`` observed as free or occupied (not unknown)."""
    if mapper is None or not hasattr(mapper, "log_odds_occ"):
        return 0
    lo = mapper.log_odds_occ
    return int(np.count_nonzero((lo < mapper.thr_free) | (lo > mapper.thr_occ)))


class TraceHook:
    """Records goal selections and their outcome; writes one compressed trace per episode."""

    def __init__(self, out_dir: str | Path, reached: float = 0.3):
        self.out_dir = Path(out_dir)
        self.reached = float(reached)

    def start(self, ctx) -> None:
        self.episode = ctx.episode
        self.mapper = ctx.mapper
        self.reached = float(getattr(ctx.agent, "goal_reached", self.reached))
        self.selections: list[dict] = []
        self._open: dict | None = None
        self._walked = 0.0
        self._last_xy: tuple[float, float] | None = None

    def _close(self, step: int, pose) -> None:
        s = self._open
        if s is None:
            return
        s["steps"] = step - s["step"]
        s["observed"] = known_voxels(self.mapper) - s.pop("_known")
        s["walked"] = round(self._walked - s.pop("_walked"), 3)
        s["reached"] = bool(math.hypot(s["goal"][0] - pose.x, s["goal"][1] - pose.y)
                            <= self.reached)
        self.selections.append(s)
        self._open = None

    def step(self, step, percept, action, info) -> None:
        pose = percept.obs.pose
        if self._last_xy is not None:
            self._walked += math.hypot(pose.x - self._last_xy[0], pose.y - self._last_xy[1])
        self._last_xy = (pose.x, pose.y)
        sel = getattr(info, "selection", None)
        if sel is None:
            return
        self._close(step, pose)
        self._open = {"step": step, "pose": [round(pose.x, 3), round(pose.y, 3)], **sel,
                      "_known": known_voxels(self.mapper), "_walked": self._walked}

    def end(self, result: dict) -> dict:
        from polo.types import Pose

        x, y, yaw = result["final_pose"]
        self._close(int(result["steps"]), Pose(x, y, yaw))
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / f"{self.episode.episode_id}.json.gz"
        body = json.dumps(jsonable({"episode_id": self.episode.episode_id,
                                    "selections": self.selections}), allow_nan=False)
        write_bytes_atomic(path, gzip.compress(body.encode(), mtime=0))
        return {"trace": display_path(path), "selections": len(self.selections)}


def read_trace(path: str | Path) -> dict:
    """A trace file back as a dict (``episode_id``, ``selections``)."""
    from polo.errors import DataFileError

    try:
        return json.loads(gzip.decompress(Path(path).read_bytes()))
    except (OSError, ValueError, EOFError) as exc:
        raise DataFileError(f"{path}: not a readable trace ({exc})") from None


def calibration(run_dirs, labels=None) -> list[dict]:
    """Predicted (the chosen cell's exploration sum) against realised exploration gain (voxels
    observed until the next selection) over the traces of each run dir: per run, the pairs, the
    Spearman rank correlation and the share of goals that observed almost nothing (< 1% of the
    run's median realised gain). Selections without an exploration sum (FBE) count only as such."""
    from scipy import stats

    from polo.errors import DataFileError

    out = []
    for i, d in enumerate(run_dirs):
        d = Path(d)
        files = sorted((d / "traces").glob("*.json.gz"))
        if not files:
            raise DataFileError(f"{d}: no traces (run it with runner.trace=true)")
        pred, real = [], []
        for f in files:
            for s in read_trace(f)["selections"]:
                if s.get("explore") is not None and s.get("steps", 0) > 0:
                    pred.append(float(s["explore"]))
                    real.append(float(s["observed"]))
        pred_a, real_a = np.asarray(pred), np.asarray(real)
        rho = float(stats.spearmanr(pred_a, real_a)[0]) if len(pred) > 2 else float("nan")
        med = float(np.median(real_a)) if len(real) else float("nan")
        out.append({"label": (labels[i] if labels else d.name), "episodes": len(files),
                    "selections": len(pred), "spearman": rho, "median_observed": med,
                    "idle_share": float(np.mean(real_a < 0.01 * med)) if len(real) else math.nan,
                    "predicted": pred_a, "observed": real_a})
    return out


def plot_calibration(rows: list[dict], path: str | Path) -> None:
    """Scatter of predicted against realised gain, one colour per run (realised gain on a log
    axis: it spans five decades; predicted sums on a linear one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 5))
    for r in rows:
        ax.scatter(r["predicted"], np.maximum(r["observed"], 1), s=6,
                   alpha=0.4, label=f"{r['label']} (ρ={r['spearman']:.2f}, n={r['selections']})")
    ax.set(yscale="log", xlabel="predicted exploration sum of the chosen goal",
           ylabel="voxels observed until the next goal (+1)",
           title="Exploration score calibration")
    ax.legend(fontsize=7)
    fig.tight_layout()
    try:
        with atomic_path(path, ".png") as tmp:
            fig.savefig(tmp, dpi=120)
    finally:
        plt.close(fig)
