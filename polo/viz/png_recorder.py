"""``recorder=png``: one top-down picture per episode, viewable anywhere (no viewer, no GL).

``<run dir>/pictures/<episode_id>.png``: the house (rooms, furniture, the goal instances and the
success region), the path driven (coloured by step), every exploration goal the agent chose, in
order, and where it ended (green cross: success). About a second per episode, at its end; the
steps only collect poses and goals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from polo.errors import PoloError, check_int
from polo.types import Action, AgentInfo, EpisodeSpec, EpisodeTruth, House, Percept
from polo.viz import episode_file


class PngRecorder:
    """Implements :class:`polo.types.Recorder` with a picture per episode.

    Args:
        output_dir: the run directory; pictures go to ``<output_dir>/pictures/<id>.png``.
        episodes: draw at most this many episodes of the run (None = every episode).
    """

    def __init__(self, *, output_dir: str, episodes: int | None):
        self.output_dir = Path(output_dir)
        self.episodes = None if episodes is None else check_int("recorder.episodes", episodes, 1)
        self._drawn = 0
        self._episode: tuple | None = None
        self._xy: list[tuple[float, float]] = []
        self._goals: list[tuple[float, float]] = []
        self.errors: dict[str, int] = {}

    @property
    def recordings_dir(self) -> Path:
        return self.output_dir / "pictures"

    def recording_path(self, episode_id: str) -> Path:
        return episode_file(self.recordings_dir, episode_id, ".png")

    def start_episode(self, episode: EpisodeSpec, house: House, truth: EpisodeTruth) -> None:
        self._xy, self._goals = [], []
        self._episode = None
        if self.episodes is not None and self._drawn >= self.episodes:
            return
        self._episode = (episode, house, truth)

    def log_step(self, step: int, percept: Percept, action: Action, info: AgentInfo | None,
                 metrics: dict[str, float]) -> None:
        if self._episode is None:
            return
        pose = percept.obs.pose
        self._xy.append((float(pose.x), float(pose.y)))
        goal = (getattr(info, "selection", None) or {}).get("goal")
        if goal is not None:
            self._goals.append((float(goal[0]), float(goal[1])))

    def end_episode(self, result: dict) -> str | None:
        if self._episode is None:
            return None
        from polo.viz.house_plot import draw_house

        episode, house, truth = self._episode
        self._episode = None
        x, y, _ = result.get("final_pose") or (None, None, None)
        xy = np.asarray(self._xy + ([(x, y)] if x is not None else []), dtype=float)
        path = self.recording_path(episode.episode_id)
        try:
            self.recordings_dir.mkdir(parents=True, exist_ok=True)
            draw_house(house, path, episode, truth,
                       trajectory={"xy": xy, "goals": self._goals, "result": result})
        except OSError as exc:
            raise PoloError(f"{path}: cannot write the episode's picture ({exc.strerror})") from exc
        self._drawn += 1
        return str(path)
