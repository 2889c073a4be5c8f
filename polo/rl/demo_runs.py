"""Recording and replaying demonstrations (``runner=demos``): the checks of its settings, one
expert episode recorded into a file, one file replayed in another observation and checked
against the recording, and the summaries of a run. The file format, the recorder and the
agents are :mod:`polo.rl.demos`'s.
"""

from __future__ import annotations

import json
import logging
import zlib
from pathlib import Path

import numpy as np

from polo.episode import check_agent, run_episode
from polo.errors import ConfigError, DataFileError, check_range
from polo.provenance import code_version
from polo.results import write_text_atomic
from polo.rl.demos import (
    DemoRecorder,
    ReplayAgent,
    executed_actions,
    files_summary,
    quantize,
    read_demo,
    write_demo,
)
from polo.rl.obs import ObsSpec
from polo.scoring.polo import check_delta_above_prior

log = logging.getLogger(__name__)


def check_experts(agents: dict, experts: list[str], mapper) -> dict:
    """``experts`` (keys of ``agents``, in order) as name -> agent; ConfigError unless each is
    a non-privileged agent named once whose map and scorer the config can serve."""
    if not experts:
        raise ConfigError("runner.experts", "name at least one expert (keys of runner.agents)")
    unknown = [k for k in experts if k not in agents]
    if unknown:
        raise ConfigError("runner.experts", f"unknown expert(s) {unknown}; runner.agents has "
                          f"{sorted(agents)}")
    if len(set(experts)) != len(experts):
        raise ConfigError("runner.experts", f"{experts} names an expert twice")
    for k in experts:
        a = agents[k]
        check_agent(a, f"runner.agents.{k}")
        if a.needs_truth:
            raise ConfigError(f"runner.agents.{k}", "is privileged (sees the ground truth); "
                              "demonstrations come from agents that see what the robot sees")
        if a.uses_maps and mapper is None:
            raise ConfigError("runner.mapper", f"expert {k!r} needs a mapper")
        scorer = getattr(a, "scorer", None)
        if scorer is not None and mapper is not None and hasattr(scorer, "delta"):
            check_delta_above_prior(scorer, mapper.p0, f"runner.agents.{k}.scorer.delta")
    return {k: agents[k] for k in experts}


def check_replay_from(value) -> Path | None:
    """``runner.replay_from``: None (record) or an existing directory of demonstrations."""
    path = None if value in (None, "") else Path(value)
    if path is not None and not path.is_dir():
        raise ConfigError("runner.replay_from", f"{path} is not a directory of "
                          "demonstrations (<run dir>/demos of runner=demos)")
    return path


def check_near_goal_distance(value) -> tuple[float, float]:
    """``runner.near_goal_distance`` as a (min, max) pair of metres, 0 <= min < max."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError("runner.near_goal_distance", f"{value!r} is not a "
                          "[min, max] pair of metres") from None
    check_range("runner.near_goal_distance[0]", lo, 0.0)
    check_range("runner.near_goal_distance[1]", hi, lo, lo_open=True)
    return lo, hi


def near_goal_episodes(sim, episodes: list, distance: tuple[float, float]) -> list:
    """``episodes`` restarted in ``distance`` m of their success region; those without such a
    start are left out (logged)."""
    near = [sim.near_goal_episode(e, *distance) for e in episodes]
    if any(e is None for e in near):
        log.info("demos: %d of %d episodes have no start in runner.near_goal_distance; "
                 "skipped", sum(e is None for e in near), len(near))
    return [e for e in near if e is not None]


def step_offset(episode_id: str, step_offset_max: int) -> int:
    """The episode's step offset, drawn in ``[0, step_offset_max]`` from its id (0 if 0)."""
    if not step_offset_max:
        return 0
    rng = np.random.default_rng([zlib.crc32(episode_id.encode()), 0x5073])
    return int(rng.integers(step_offset_max + 1))


def record_demo(path: Path, *, sim, detector, mapper, agent, episode, spec: ObsSpec,
                group: str, labelled: bool, offset: int, checked_distance: float,
                max_steps: int, seed: int) -> dict:
    """Run ``agent`` on ``episode`` (:func:`polo.episode.run_episode`), recording the
    observation of ``spec`` from step ``offset`` on and the executed action (``labelled``: the
    agent's :attr:`last_label`); write the file of expert ``group`` to ``path``; return the
    episode's result."""
    rec = DemoRecorder(spec, labels=agent if labelled else None, step_offset=offset)
    result = run_episode(sim=sim, detector=detector, mapper=mapper, agent=agent,
                         episode=episode, checked_distance=checked_distance, recorder=rec,
                         max_steps=max_steps, seed=seed)
    write_demo(path, image=np.stack(rec.images), state=np.stack(rec.states),
               action=np.array(rec.actions), episode_id=episode.episode_id, expert=group,
               goal_category=episode.goal_category, success=bool(result["success"]),
               spl=float(result["spl"]), steps=int(result["steps"]),
               code_version=code_version(), obs_spec=json.dumps(spec.to_dict()))
    return result


def recorded_max_steps(src: Path, demo: dict) -> int | None:
    """The rollout limit of a file's run, read from the summaries of the run dir that holds
    it; None when unknown (a DAgger episode then counts as ended by STOP)."""
    summaries = sorted(src.parent.resolve().parent.parent.glob("summary*.json"))
    for p in summaries:
        try:
            s = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if demo["expert"] in s.get("experts", {}):
            return int(s["max_steps"])
    return None


def replay_episode(src: Path, by_id: dict, episodes: int, sim, near_goal_distance):
    """The episode of demonstration file ``src`` among ``by_id`` (the first ``episodes``
    train episodes by id), restarted near its goal for a ``_near`` file."""
    eid = src.stem
    near = eid.endswith("_near")
    ep = by_id.get(eid[: -len("_near")] if near else eid)
    if ep is None:
        raise ConfigError("runner.episodes", f"{src}: episode {eid} is not among the first "
                          f"{episodes} train episodes; raise runner.episodes")
    if near:
        ep = sim.near_goal_episode(ep, *near_goal_distance)
        if ep is None or ep.episode_id != eid:
            raise ConfigError("runner.near_goal_distance", f"{src}: no near-goal start in "
                              f"{list(near_goal_distance)} m; use the distance it "
                              "was recorded with")
    return ep


def replay_demo(src: Path, dst: Path, *, sim, detector, episode, spec: ObsSpec,
                checked_distance: float, seed: int) -> dict:
    """Re-render the demonstration file ``src`` (of ``episode``) in the observation ``spec``:
    replay its executed actions, check the replay against the file (the channels and state
    features both observations share, and the outcome), write it to ``dst`` with the recorded
    labels; return the replayed episode's result."""
    demo = read_demo(src)
    old = ObsSpec.from_dict(demo["obs_spec"])
    limit = int(demo["steps"])
    executed = executed_actions(demo, recorded_max_steps(src, demo))
    offset = int(round(float(demo["state"][0, 4]) * old.max_steps))
    agent = ReplayAgent(executed, demo["action"])
    rec = DemoRecorder(spec, labels=agent, step_offset=offset)
    result = run_episode(sim=sim, detector=detector, mapper=None, agent=agent,
                         episode=episode, checked_distance=checked_distance,
                         recorder=rec, max_steps=limit, seed=seed)
    image, state = np.stack(rec.images), np.stack(rec.states)
    where = f"{src}: replay differs from the recording"
    if len(image) != limit:
        raise DataFileError(f"{where} (ran {len(image)} of {limit} steps)")
    n_ch = min(old.channels, spec.channels)
    n_state = min(old.state_size, spec.state_size)
    if (old.width, old.height) == (spec.width, spec.height):
        bad = np.abs(quantize(image[:, :n_ch]).astype(np.int16)
                     - quantize(demo["image"][:, :n_ch]).astype(np.int16)).max()
        if bad > 1:
            raise DataFileError(f"{where} (image off by {bad} / 255)")
    err = float(np.abs(state[:, :n_state] - demo["state"][:, :n_state]).max())
    if err > 1e-4 or bool(result["success"]) != bool(demo["success"]):
        raise DataFileError(f"{where} (state off by {err:.2g}, success "
                            f"{result['success']} vs {demo['success']}); was it recorded "
                            "with another runner.near_goal_distance or code version?")
    write_demo(dst, image=image, state=state, action=np.asarray(demo["action"]),
               episode_id=demo["episode_id"], expert=demo["expert"],
               goal_category=demo["goal_category"], success=bool(demo["success"]),
               spl=float(demo["spl"]), steps=limit, code_version=code_version(),
               obs_spec=json.dumps(spec.to_dict()))
    return result


def expert_summary(files: list[Path], new_episodes: int, new_steps: int, wall: float) -> dict:
    """:func:`files_summary` of an expert's files, with the episodes, steps and wall seconds
    this command recorded."""
    return {**files_summary(files), "new_episodes": new_episodes, "new_steps": new_steps,
            "wall_s": round(wall, 2),
            "s_per_step": round(wall / new_steps, 4) if new_steps else None}


def replay_summary(replay_from: Path, spec: ObsSpec, files: list[Path], demo_dir: Path,
                   new_episodes: int, new_steps: int, wall: float) -> dict:
    """The summary of a replay: the new observation, what this command replayed and
    :func:`files_summary` of each group's re-rendered ``files`` (under ``demo_dir``)."""
    summary = {"replay_from": str(replay_from), "obs_spec": spec.to_dict(),
               "new_episodes": new_episodes, "new_steps": new_steps, "wall_s": round(wall, 1),
               "s_per_step": round(wall / new_steps, 4) if new_steps else None,
               "experts": {}}
    for g in sorted({f.parent.name for f in files}):
        summary["experts"][g] = files_summary(
            [demo_dir / g / f.name for f in files if f.parent.name == g])
    return summary


def dagger_learner(driver: str):
    """The ``agent=rl`` policy of zip ``driver`` that drives DAgger's episodes (stochastic, on
    the CPU). It builds its own observation (its zip's spec) from each percept, so it may
    observe another one than the demonstrations record (e.g. no receptacle channel)."""
    from polo.agents.rl_agent import RLAgent

    return RLAgent(name="rl", policy_path=str(driver), deterministic=False,
                   stop_threshold="policy", device="cpu", num_threads=None)


def write_summary(output_dir: Path, shard: int, num_shards: int, summary: dict) -> None:
    """``summary.json`` of ``output_dir`` (``summary-JJJ-of-KKK.json`` with several jobs)."""
    output_dir.mkdir(parents=True, exist_ok=True)
    name = ("summary.json" if num_shards == 1
            else f"summary-{shard:03d}-of-{num_shards:03d}.json")
    write_text_atomic(output_dir / name, json.dumps(summary, indent=1))
