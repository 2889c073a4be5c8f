"""One episode of the perception-mapping-acting loop.

Algorithms return data. Everything that watches an episode is an :class:`polo.types.EpisodeHook`
run by :func:`run_episode`: the ground-truth coverage metrics (:class:`CoverageHook`, always
first), the outcome and stall fields (:class:`polo.metrics.search.SearchMetricsHook`), the
caller's hooks (traces, goal sightings, datagen's pair collector, a progress bar) and the
trajectory recorder (:class:`RecorderHook`, always last).
"""

from __future__ import annotations

import math
import time
import zlib

from polo.errors import ConfigError
from polo.metrics.episode import distance_to_goal, is_success, per_distance, soft_spl, spl
from polo.metrics.search import SearchMetricsHook, stop_reason
from polo.types import (
    Action,
    Agent,
    Detector,
    EpisodeContext,
    EpisodeSpec,
    Mapper,
    Percept,
    Recorder,
    Task,
)


def episode_seed(episode_id: str, salt: int = 0) -> int:
    """A stable per-episode seed (same episode -> same detector noise and agent randomness)."""
    return (zlib.crc32(episode_id.encode()) + 7919 * salt) % (2**31 - 1)


AGENT_MEMBERS = ("name", "uses_maps", "uses_beta", "needs_truth", "last_info", "seed", "reset",
                 "set_truth", "act")


def check_agent(agent, key: str = "agent") -> None:
    """Raise a one-line :class:`polo.errors.ConfigError` (on config ``key``) naming the members
    of the :class:`polo.types.Agent` protocol that ``agent`` lacks."""
    missing = [m for m in AGENT_MEMBERS if not hasattr(agent, m)]
    if missing:
        raise ConfigError(key, f"{type(agent).__name__} lacks {', '.join(missing)} of the "
                          "Agent protocol (subclass polo.types.BaseAgent for the defaults)")


class CoverageHook:
    """Ground-truth coverage (:class:`polo.metrics.coverage.CoverageTracker`) of every
    observation of the episode; publishes the running areas in ``ctx.metrics`` for later hooks
    (the recorder) and adds the areas, their curves, E/D and CP/D to the record."""

    def __init__(self, checked_distance: float):
        self.checked_distance = checked_distance

    def start(self, ctx: EpisodeContext) -> None:
        from polo.metrics.coverage import CoverageTracker

        self.ctx = ctx
        self.tracker = CoverageTracker(truth=ctx.truth, camera=ctx.camera,
                                       checked_distance=self.checked_distance)
        self.floor_area = round(float(ctx.truth.floor.sum()) * ctx.truth.grid.resolution ** 2, 3)

    def _update(self, obs) -> None:
        t = self.tracker
        t.update(obs)
        self.ctx.metrics.update(explored_area=t.explored_area, floor_area=self.floor_area,
                                checked_area=t.checked_area)

    def step(self, step, percept, action, info) -> None:
        self._update(percept.obs)

    def end(self, result: dict) -> dict:
        t = self.tracker
        if not result["called_stop"]:
            self._update(self.ctx.obs)  # the observation after the final step still counts
        return {"e_d": per_distance(t.explored_area, result["path_length"]),
                "cp_d": per_distance(t.checked_area, result["path_length"]),
                "explored_area": t.explored_area, "floor_area": self.floor_area,
                "checked_area": t.checked_area,
                "explored_curve": [round(float(v), 3) for v in t.explored_curve],
                "checked_curve": [round(float(v), 3) for v in t.checked_curve]}


class RecorderHook:
    """A :class:`polo.types.Recorder` (rerun, png, demonstrations) as an episode hook: each
    step is logged with the running figures of ``ctx.metrics``; the record gains the
    recording's path and the recorder's logging failures, if any."""

    def __init__(self, recorder: Recorder):
        self.recorder = recorder

    def start(self, ctx: EpisodeContext) -> None:
        self.ctx = ctx
        self.recorder.start_episode(ctx.episode, ctx.house, ctx.truth)

    def step(self, step, percept, action, info) -> None:
        self.recorder.log_step(step, percept, action, info, dict(self.ctx.metrics))

    def end(self, result: dict) -> dict:
        out: dict = {}
        path = self.recorder.end_episode(result)
        if path:
            out["recording"] = path
        if self.recorder.errors:
            out["recording_errors"] = dict(self.recorder.errors)
        return out


def run_episode(
    *,
    sim,
    detector: Detector,
    mapper: Mapper | None,
    agent: Agent,
    episode: EpisodeSpec,
    checked_distance: float,
    recorder: Recorder | None = None,
    max_steps: int | None = None,
    seed: int = 0,
    hooks: tuple = (),
) -> dict:
    """Run ``agent`` on ``episode`` until STOP or ``max_steps``; return the episode's record.
    ``checked_distance`` is the coverage metrics' (``runner.checked_distance``). ``hooks``
    (:class:`polo.types.EpisodeHook`) observe every step, in order, after the coverage and
    before the ``recorder``'s; the fields their ``end`` returns join the record."""
    check_agent(agent)
    t0 = time.perf_counter()
    obs = sim.reset(episode)
    truth = sim.truth
    camera = sim.camera
    task = Task(
        goal_category=episode.goal_category, receptacle_category=episode.receptacle_category
    )
    ep_seed = episode_seed(episode.episode_id, seed)
    detector.reset(
        goal_category=episode.goal_category,
        receptacle_category=episode.receptacle_category,
        instance_categories=sim.house.instance_categories(),
        camera=camera,
        seed=ep_seed,
    )
    maps = mapper if agent.uses_maps else None
    if maps is not None:
        maps.reset(obs.pose, camera, task)
    agent.seed(ep_seed)
    agent.reset(task, camera)
    if agent.needs_truth:  # the oracle, and only the oracle
        agent.set_truth(truth)
    everyone = (CoverageHook(checked_distance), SearchMetricsHook(), *hooks,
                *((RecorderHook(recorder),) if recorder is not None else ()))
    ctx = EpisodeContext(episode=episode, house=sim.house, truth=truth, camera=camera,
                         agent=agent, mapper=maps, obs=obs)
    for h in everyone:
        h.start(ctx)

    t_loop = time.perf_counter()
    limit = max_steps if max_steps is not None else sim.max_steps
    path_length = 0.0
    collisions = 0
    called_stop = False
    reason = None
    steps = 0
    while steps < limit:
        detection = detector(obs)
        if maps is not None:
            maps.update(obs, detection)
        percept = Percept(obs=obs, detection=detection, maps=maps)
        action = Action(agent.act(percept))
        ctx.metrics["path_length"] = path_length
        for h in everyone:
            h.step(steps, percept, action, agent.last_info)
        steps += 1
        if action == Action.STOP:
            called_stop = True
            reason = stop_reason(getattr(agent.last_info, "mode", None))
            break
        prev = obs.pose
        obs = sim.step(action)
        ctx.obs = obs
        path_length += math.hypot(obs.pose.x - prev.x, obs.pose.y - prev.y)
        collisions += int(obs.collided)

    success = is_success(truth, obs.pose, called_stop)
    to_goal = distance_to_goal(truth, obs.pose)
    t_end = time.perf_counter()
    wall, loop = t_end - t0, t_end - t_loop
    result = {
        "episode_id": episode.episode_id,
        "split": episode.split,
        "house_seed": episode.house_seed,
        "goal_category": episode.goal_category,
        "receptacle_category": episode.receptacle_category,
        "success": float(success),
        "spl": spl(success, episode.shortest_path, path_length),
        "softspl": soft_spl(to_goal, episode.shortest_path, path_length),
        "distance_to_goal": to_goal if math.isfinite(to_goal) else None,
        "path_length": path_length,
        "shortest_path": episode.shortest_path,
        "steps": steps,
        "called_stop": called_stop,
        "stop_reason": reason,
        "collisions": collisions,
        "final_pose": [obs.pose.x, obs.pose.y, obs.pose.yaw],
        "wall_time_s": wall,
        "reset_time_s": t_loop - t0,
        "steps_per_s": steps / loop if loop > 0 else float("nan"),  # the loop, without reset
    }
    for h in everyone:
        result.update(h.end(result))
    return result


class StepProgressHook:
    """Shows the running episode's step on the progress bar (every 25 steps), so a slow episode
    (POLo exact: about a minute) visibly advances; it adds nothing to the record."""

    EVERY = 25

    def __init__(self, bar):
        self.bar = bar

    def start(self, ctx) -> None:
        self._id = ctx.episode.episode_id

    def step(self, step, percept, action, info) -> None:
        if step % self.EVERY == 0:
            self.bar.set_postfix_str(f"{self._id} step {step}", refresh=True)

    def end(self, result: dict) -> dict:
        return {}
