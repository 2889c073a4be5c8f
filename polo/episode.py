"""One episode of the perception-mapping-acting loop.

Algorithms return data; the only side channel is the optional recorder, which the runner owns.
"""

from __future__ import annotations

import math
import time
import zlib

from polo.metrics.episode import distance_to_goal, is_success, per_distance, soft_spl, spl
from polo.metrics.search import search_metrics, stop_reason
from polo.types import Action, Agent, Detector, EpisodeSpec, Mapper, Percept, Recorder, Task


def episode_seed(episode_id: str, salt: int = 0) -> int:
    """A stable per-episode seed (same episode -> same detector noise and agent randomness)."""
    return (zlib.crc32(episode_id.encode()) + 7919 * salt) % (2**31 - 1)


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
    """Run ``agent`` on ``episode`` until STOP or ``max_steps``; return the episode's metrics.
    ``checked_distance`` is the coverage metrics' (``runner.checked_distance``). ``hooks``
    (:class:`polo.types.EpisodeHook`) observe every step; the fields their ``end`` returns join
    the record."""
    from polo.metrics.coverage import CoverageTracker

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
    uses_maps = bool(getattr(agent, "uses_maps", False)) and mapper is not None
    if uses_maps:
        mapper.reset(obs.pose, camera, task)
    if hasattr(agent, "seed"):
        agent.seed(ep_seed)
    agent.reset(task, camera)
    if getattr(agent, "needs_truth", False):  # the oracle, and only the oracle
        agent.set_truth(truth)
    coverage = CoverageTracker(truth=truth, camera=camera, checked_distance=checked_distance)
    for h in hooks:
        h.start(episode, agent, mapper if uses_maps else None)
    if recorder is not None:
        recorder.start_episode(episode, sim.house, truth)

    t_loop = time.perf_counter()
    limit = max_steps if max_steps is not None else sim.max_steps
    path_length = 0.0
    collisions = 0
    called_stop = False
    reason = None
    steps = 0
    while steps < limit:
        detection = detector(obs)
        if uses_maps:
            mapper.update(obs, detection)
        coverage.update(obs)
        percept = Percept(obs=obs, detection=detection, maps=mapper if uses_maps else None)
        action = Action(agent.act(percept))
        for h in hooks:
            h.step(steps, percept, action, getattr(agent, "last_info", None))
        if recorder is not None:
            recorder.log_step(
                steps,
                percept,
                action,
                getattr(agent, "last_info", None),
                {
                    "explored_area": coverage.explored_area,
        "floor_area": round(float(truth.floor.sum()) * truth.grid.resolution ** 2, 3),
                    "checked_area": coverage.checked_area,
                    "path_length": path_length,
                },
            )
        steps += 1
        if action == Action.STOP:
            called_stop = True
            info = getattr(agent, "last_info", None)
            reason = stop_reason(getattr(info, "mode", None))
            break
        prev = obs.pose
        obs = sim.step(action)
        path_length += math.hypot(obs.pose.x - prev.x, obs.pose.y - prev.y)
        collisions += int(obs.collided)
    else:
        # the last observation after the final step still counts for coverage
        coverage.update(obs)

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
        "e_d": per_distance(coverage.explored_area, path_length),
        "cp_d": per_distance(coverage.checked_area, path_length),
        "path_length": path_length,
        "shortest_path": episode.shortest_path,
        "steps": steps,
        "called_stop": called_stop,
        "stop_reason": reason,
        "collisions": collisions,
        "explored_area": coverage.explored_area,
        "floor_area": round(float(truth.floor.sum()) * truth.grid.resolution ** 2, 3),
        "checked_area": coverage.checked_area,
        "explored_curve": [round(float(v), 3) for v in coverage.explored_curve],
        "checked_curve": [round(float(v), 3) for v in coverage.checked_curve],
        "final_pose": [obs.pose.x, obs.pose.y, obs.pose.yaw],
        "wall_time_s": wall,
        "reset_time_s": t_loop - t0,
        "steps_per_s": steps / loop if loop > 0 else float("nan"),  # the loop, without reset
    }
    result.update(search_metrics(result))  # outcome, stall, explored area at fixed steps
    for h in hooks:
        result.update(h.end(result))
    if recorder is not None:
        path = recorder.end_episode(result)
        if path:
            result["recording"] = path
        if getattr(recorder, "errors", None):
            result["recording_errors"] = dict(recorder.errors)
    return result


class StepProgressHook:
    """Shows the running episode's step on the progress bar (every 25 steps), so a slow episode
    (POLo exact: about a minute) visibly advances; it adds nothing to the record."""

    EVERY = 25

    def __init__(self, bar):
        self.bar = bar

    def start(self, episode, agent, mapper) -> None:
        self._id = episode.episode_id

    def step(self, step, percept, action, info) -> None:
        if step % self.EVERY == 0:
            self.bar.set_postfix_str(f"{self._id} step {step}", refresh=True)

    def end(self, result: dict) -> dict:
        return {}
