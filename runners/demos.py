"""``runner=demos``: expert demonstrations for the RL baseline, in the RL policy's observation.

The experts (``runner.experts``: keys of ``runner.agents``, by default FBE and POLo-R, both
non-privileged: they see only what the robot senses) run train-split episodes with the sim,
detector and mapper of the config, exactly as ``runner=eval`` runs them
(:func:`polo.episode.run_episode`, detector seeded per episode with
:func:`polo.episode.episode_seed`). At every step the runner records the observation the RL policy
would get there (:func:`polo.rl.obs.build_observation` with the :class:`polo.rl.obs.ObsSpec` of
``runner=train_rl``: its ``obs_width`` / ``obs_height`` / ``max_steps`` and the camera's range)
and the expert's action. One compressed file per (expert, episode),
``<output_dir>/demos/<expert>/<episode_id>.npz`` (format: :mod:`polo.rl.demos`; read with
:func:`polo.rl.demos.load_demos`), and ``summary.json`` (per expert: episodes, successful
episodes, steps, bytes on disk; wall seconds and steps of the episodes this command ran).

``runner.replay_from=<a demos dir>`` re-renders recorded demonstrations in this runner's
observation (for example with ``runner.obs_receptacle=true``) without running the experts again:
each file's executed actions are replayed through the same episode (same start, same
per-episode detector seed, so the same sensing), the recorded labels are kept, and the replay
is checked against the file (the channels and state features both observations share must agree,
and the outcome too) before its new file is written under the same ``<expert>/<name>.npz``.

Resumable (files already there are skipped) and deterministic (the same command writes
byte-identical files). ``shard``/``num_shards`` split the episodes over jobs writing into the
same ``output_dir``.

Measured cost (``polo/assets/rl/README.md``, "Demonstrations"; 2 shared CPU cores, one process)::

    python run.py runner=demos runner.episodes=20 runner.max_steps=500

FBE: 20 episodes, 6 successful, 7,038 steps, 268 bytes/step, 0.0125 s/step; POLo-R: 20
episodes, 6 successful, 7,668 steps, 253 bytes/step, 0.0202 s/step (3.8 MB, ~4 min in all).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from tqdm.auto import tqdm

from polo.errors import ConfigError, check_choice, check_int, check_range
from polo.rl.demo_runs import (
    check_experts,
    check_near_goal_distance,
    check_replay_from,
    dagger_learner,
    expert_summary,
    near_goal_episodes,
    record_demo,
    replay_demo,
    replay_episode,
    replay_summary,
    step_offset,
    write_summary,
)
from polo.rl.demos import DaggerDriver, demo_files
from polo.rl.obs import ObsSpec
from polo.rundir import ShardDir, safe_name

log = logging.getLogger(__name__)


class DemosRunner:
    """Record expert demonstrations.

    Args:
        sim, detector, mapper: the instantiated components.
        agents: name -> agent; ``experts`` picks which of them run.
        experts: names of the experts to run, in order (keys of ``agents``).
        output_dir: files go to ``output_dir/demos/<expert>/``; ``summary.json`` here.
        episodes: the first ``episodes`` train episodes (every expert runs each of them).
        shard, num_shards: this job runs episodes ``i`` with ``i % num_shards == shard``.
        max_steps: episode length limit of the expert rollouts.
        checked_distance: coverage metric distance of :func:`polo.episode.run_episode`.
        obs_width, obs_height, obs_max_steps, obs_prev_action: the RL observation
            (``runner=train_rl``'s ``obs_width``, ``obs_height``, training horizon ``max_steps``
            and ``obs_prev_action``).
        obs_receptacle: the image's third channel, the detector's receptacle score
            (``runner=train_rl``'s ``obs_receptacle``).
        replay_from: None = run the experts; else a ``demos/`` directory whose files are
            re-rendered in this runner's observation (module docstring); ``episodes`` must
            cover their train episodes, ``near_goal_distance`` be the one they were recorded
            with; ``experts``, ``driver``, ``start`` and ``step_offset_max`` are not used (the
            step offset is read back from each file).
        driver: None = the experts drive; else a policy zip of ``runner=train_rl`` that drives
            while each expert labels (DAgger, :class:`DaggerDriver`): files go to
            ``demos/<expert>_dagger/`` and hold the expert's action at the learner's states.
        driver_mix: with a driver, the probability that a step executes the expert's action.
        start: "episode" = each train episode as the split defines it; "near_goal" = the same
            episodes restarted at a geodesic in ``near_goal_distance`` of the success region
            (:meth:`polo.sim.episodes.EpisodeDataset.near_goal_episode`; files go to
            ``demos/<expert>_near/``): the approach and STOP a whole search holds only at its end.
        near_goal_distance: [min, max] m, with ``start=near_goal``.
        step_offset_max: the step count the recorded observation starts from is drawn per
            episode in ``[0, step_offset_max]`` (the step-fraction feature then matches a search
            already under way; near-goal episodes start where whole ones end); 0 = from 0.
        progress: tqdm progress bar.
        seed: salt of the per-episode seeds (as ``runner=eval``).
        config: the resolved config (set by ``run.py``; not stored in the files).
    """

    def __init__(
        self,
        *,
        sim,
        detector,
        mapper,
        agents: dict,
        experts: list[str],
        output_dir: str,
        episodes: int,
        shard: int,
        num_shards: int,
        max_steps: int,
        checked_distance: float,
        obs_width: int,
        obs_height: int,
        obs_max_steps: int,
        obs_prev_action: bool,
        driver: str | None,
        driver_mix: float,
        start: str,
        near_goal_distance: list[float],
        step_offset_max: int,
        progress: bool,
        seed: int,
        obs_receptacle: bool,
        replay_from: str | None,
        config: dict | None = None,
    ):
        experts = check_experts(dict(agents or {}), list(experts or []), mapper)
        self.episodes = check_int("runner.episodes", episodes, 1)
        self.num_shards = check_int("runner.num_shards", num_shards, 1)
        self.shard = check_int("runner.shard", shard, 0, self.num_shards - 1)
        self.max_steps = check_int("runner.max_steps", max_steps, 1)
        check_range("runner.checked_distance", checked_distance, 0, lo_open=True)
        self.spec = ObsSpec(width=check_int("runner.obs_width", obs_width, 1),
                            height=check_int("runner.obs_height", obs_height, 1),
                            max_depth=float(sim.camera.max_depth),
                            max_steps=check_int("runner.obs_max_steps", obs_max_steps, 1),
                            prev_action=bool(obs_prev_action),
                            receptacle=bool(obs_receptacle))
        self.replay_from = check_replay_from(replay_from)
        self.sim, self.detector, self.mapper = sim, detector, mapper
        self.agents = experts
        check_range("runner.driver_mix", driver_mix, 0, 1)
        self.driver_mix = float(driver_mix)
        self.learner = None if driver in (None, "") else dagger_learner(driver)
        check_choice("runner.start", start, ("episode", "near_goal"))
        self.start = str(start)
        self.near_goal_distance = check_near_goal_distance(near_goal_distance)
        self.step_offset_max = check_int("runner.step_offset_max", step_offset_max, 0)
        self.output_dir = Path(output_dir)
        self.checked_distance = float(checked_distance)
        self.progress = bool(progress)
        self.seed = int(seed)
        self.config = config or {}

    @property
    def demo_dir(self) -> Path:
        return self.output_dir / "demos"

    def key(self, expert: str) -> str:
        """The file group of ``expert``: its name, ``_dagger`` appended with a driver and
        ``_near`` with near-goal starts."""
        return (expert + ("" if self.learner is None else "_dagger")
                + ("_near" if self.start == "near_goal" else ""))

    def path(self, expert: str, episode_id: str) -> Path:
        return self.demo_dir / self.key(expert) / f"{safe_name(episode_id)}.npz"

    def record(self, expert: str, episode) -> dict:
        """Run ``expert`` (or the driver, labelled by it) on ``episode``; write its file; return
        the episode's result."""
        agent = self.agents[expert]
        if self.learner is not None:
            agent = DaggerDriver(agent, self.learner, self.driver_mix)
        return record_demo(self.path(expert, episode.episode_id), sim=self.sim,
                           detector=self.detector, mapper=self.mapper, agent=agent,
                           episode=episode, spec=self.spec, group=self.key(expert),
                           labelled=self.learner is not None,
                           offset=step_offset(episode.episode_id, self.step_offset_max),
                           checked_distance=self.checked_distance, max_steps=self.max_steps,
                           seed=self.seed)

    def run_replay(self) -> dict:
        files = demo_files(self.replay_from)
        if not files:
            raise ConfigError("runner.replay_from", f"{self.replay_from}: no demonstration files")
        by_id = {e.episode_id: e for e in self.sim.episodes("train", self.episodes)}
        mine = [f for i, f in enumerate(files) if i % self.num_shards == self.shard]
        todo = [f for f in mine if not (self.demo_dir / f.parent.name / f.name).exists()]
        if len(todo) < len(mine):
            log.info("demos: resuming replay, %d of %d files there", len(mine) - len(todo),
                     len(mine))
        new_steps, t0 = 0, time.perf_counter()
        bar = tqdm(todo, desc="replay", unit="ep", disable=not self.progress, dynamic_ncols=True)
        for f in bar:
            ep = replay_episode(f, by_id, self.episodes, self.sim, self.near_goal_distance)
            r = replay_demo(f, self.demo_dir / f.parent.name / f.name, sim=self.sim,
                            detector=self.detector, episode=ep, spec=self.spec,
                            checked_distance=self.checked_distance, seed=self.seed)
            new_steps += int(r["steps"])
            bar.set_postfix(group=f.parent.name, steps=r["steps"])
        wall = time.perf_counter() - t0
        summary = replay_summary(self.replay_from, self.spec, mine, self.demo_dir, len(todo),
                                 new_steps, wall)
        write_summary(self.output_dir, self.shard, self.num_shards, summary)
        log.info("demos: replayed %d files (%d steps) in %.0f s", len(todo), new_steps, wall)
        return summary

    def run(self) -> dict:
        with ShardDir(self.output_dir, shard=self.shard, num_shards=self.num_shards):
            return self.run_replay() if self.replay_from is not None else self.run_record()

    def run_record(self) -> dict:
        eps = self.sim.episodes("train", self.episodes)
        if self.start == "near_goal":
            eps = near_goal_episodes(self.sim, eps, self.near_goal_distance)
        mine = [e for i, e in enumerate(eps) if i % self.num_shards == self.shard]
        jobs = [(x, e) for x in self.agents for e in mine]
        todo = [(x, e) for x, e in jobs if not self.path(x, e.episode_id).exists()]
        if len(todo) < len(jobs):
            log.info("demos: resuming, %d of %d files there", len(jobs) - len(todo), len(jobs))
        wall = {x: 0.0 for x in self.agents}
        new = {x: {"episodes": 0, "steps": 0} for x in self.agents}
        bar = tqdm(todo, desc="demos", unit="ep", disable=not self.progress, dynamic_ncols=True)
        for expert, ep in bar:
            t0 = time.perf_counter()
            r = self.record(expert, ep)
            wall[expert] += time.perf_counter() - t0
            new[expert]["episodes"] += 1
            new[expert]["steps"] += int(r["steps"])
            bar.set_postfix(expert=expert, steps=r["steps"], success=int(r["success"]))
        summary = {"episodes_requested": self.episodes, "max_steps": self.max_steps,
                   "obs_spec": self.spec.to_dict(), "experts": {}}
        for x in self.agents:
            summary["experts"][self.key(x)] = expert_summary(
                [self.path(x, e.episode_id) for e in mine], new[x]["episodes"],
                new[x]["steps"], wall[x])
        write_summary(self.output_dir, self.shard, self.num_shards, summary)
        for x, s in summary["experts"].items():
            log.info("demos %s: %d episodes (%d successful), %d steps, %d bytes", x,
                     s["episodes"], s["successful_episodes"], s["steps"], s["bytes"])
        return summary
