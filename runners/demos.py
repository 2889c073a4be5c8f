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

import json
import logging
import time
import zlib
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from polo.episode import run_episode
from polo.errors import ConfigError, DataFileError, check_choice, check_int, check_range
from polo.provenance import code_version
from polo.results import write_text_atomic
from polo.rl.demos import (
    DaggerDriver,
    DemoRecorder,
    ReplayAgent,
    executed_actions,
    files_summary,
    quantize,
    read_demo,
    write_demo,
)
from polo.rl.obs import ObsSpec
from polo.rundir import safe_name
from polo.scoring.polo import check_delta_above_prior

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
        agents = dict(agents or {})
        experts = list(experts or [])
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
            if not hasattr(a, "act") or not hasattr(a, "reset"):
                raise ConfigError(f"runner.agents.{k}", f"{type(a).__name__} is not an agent")
            if getattr(a, "needs_truth", False):
                raise ConfigError(f"runner.agents.{k}", "is privileged (sees the ground truth); "
                                  "demonstrations come from agents that see what the robot sees")
            if getattr(a, "uses_maps", False) and mapper is None:
                raise ConfigError("runner.mapper", f"expert {k!r} needs a mapper")
            scorer = getattr(a, "scorer", None)
            if scorer is not None and mapper is not None and hasattr(scorer, "delta"):
                check_delta_above_prior(scorer, mapper.p0, f"runner.agents.{k}.scorer.delta")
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
        self.replay_from = None if replay_from in (None, "") else Path(replay_from)
        if self.replay_from is not None and not self.replay_from.is_dir():
            raise ConfigError("runner.replay_from", f"{self.replay_from} is not a directory of "
                              "demonstrations (<run dir>/demos of runner=demos)")
        self.sim, self.detector, self.mapper = sim, detector, mapper
        self.agents = {k: agents[k] for k in experts}
        check_range("runner.driver_mix", driver_mix, 0, 1)
        self.driver_mix = float(driver_mix)
        self.learner = None
        if driver not in (None, ""):
            from polo.agents.rl_agent import RLAgent

            self.learner = RLAgent(name="rl", policy_path=str(driver), deterministic=False,
                                   stop_threshold="policy", device="cpu",
                                   num_threads=None)
            # the learner builds its own observation (its zip's spec) from each percept, so it
            # may observe another one than the demonstrations record (e.g. no receptacle channel)
        check_choice("runner.start", start, ("episode", "near_goal"))
        self.start = str(start)
        try:
            lo, hi = (float(v) for v in near_goal_distance)
        except (TypeError, ValueError):
            raise ConfigError("runner.near_goal_distance", f"{near_goal_distance!r} is not a "
                              "[min, max] pair of metres") from None
        check_range("runner.near_goal_distance[0]", lo, 0.0)
        check_range("runner.near_goal_distance[1]", hi, lo, lo_open=True)
        self.near_goal_distance = (lo, hi)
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
        offset = 0
        if self.step_offset_max:
            rng = np.random.default_rng([zlib.crc32(episode.episode_id.encode()), 0x5073])
            offset = int(rng.integers(self.step_offset_max + 1))
        rec = DemoRecorder(self.spec, labels=agent if self.learner is not None else None,
                           step_offset=offset)
        result = run_episode(sim=self.sim, detector=self.detector, mapper=self.mapper,
                             agent=agent, episode=episode,
                             checked_distance=self.checked_distance, recorder=rec,
                             max_steps=self.max_steps, seed=self.seed)
        write_demo(self.path(expert, episode.episode_id), image=np.stack(rec.images),
                   state=np.stack(rec.states), action=np.array(rec.actions),
                   episode_id=episode.episode_id, expert=self.key(expert),
                   goal_category=episode.goal_category, success=bool(result["success"]),
                   spl=float(result["spl"]), steps=int(result["steps"]),
                   code_version=code_version(), obs_spec=json.dumps(self.spec.to_dict()))
        return result

    def replay(self, src: Path, episode) -> dict:
        """Re-render the demonstration file ``src`` (of ``episode``) in this runner's
        observation, check it against the file, write it under the same group and name; return
        the replayed episode's result."""
        demo = read_demo(src)
        old = ObsSpec.from_dict(demo["obs_spec"])
        limit = int(demo["steps"])
        executed = executed_actions(demo, self._recorded_max_steps(src, demo))
        offset = int(round(float(demo["state"][0, 4]) * old.max_steps))
        agent = ReplayAgent(executed, demo["action"])
        rec = DemoRecorder(self.spec, labels=agent, step_offset=offset)
        result = run_episode(sim=self.sim, detector=self.detector, mapper=None, agent=agent,
                             episode=episode, checked_distance=self.checked_distance,
                             recorder=rec, max_steps=limit, seed=self.seed)
        image, state = np.stack(rec.images), np.stack(rec.states)
        where = f"{src}: replay differs from the recording"
        if len(image) != limit:
            raise DataFileError(f"{where} (ran {len(image)} of {limit} steps)")
        n_ch = min(old.channels, self.spec.channels)
        n_state = min(old.state_size, self.spec.state_size)
        if (old.width, old.height) == (self.spec.width, self.spec.height):
            bad = np.abs(quantize(image[:, :n_ch]).astype(np.int16)
                         - quantize(demo["image"][:, :n_ch]).astype(np.int16)).max()
            if bad > 1:
                raise DataFileError(f"{where} (image off by {bad} / 255)")
        err = float(np.abs(state[:, :n_state] - demo["state"][:, :n_state]).max())
        if err > 1e-4 or bool(result["success"]) != bool(demo["success"]):
            raise DataFileError(f"{where} (state off by {err:.2g}, success "
                                f"{result['success']} vs {demo['success']}); was it recorded "
                                "with another runner.near_goal_distance or code version?")
        dst = self.demo_dir / src.parent.name / src.name
        write_demo(dst, image=image, state=state, action=np.asarray(demo["action"]),
                   episode_id=demo["episode_id"], expert=demo["expert"],
                   goal_category=demo["goal_category"], success=bool(demo["success"]),
                   spl=float(demo["spl"]), steps=limit, code_version=code_version(),
                   obs_spec=json.dumps(self.spec.to_dict()))
        return result

    @staticmethod
    def _recorded_max_steps(src: Path, demo: dict) -> int | None:
        """The rollout limit of a file's run, read from the summaries of the run dir that
        holds it; None when unknown (a DAgger episode then counts as ended by STOP)."""
        summaries = sorted(src.parent.resolve().parent.parent.glob("summary*.json"))
        for p in summaries:
            try:
                s = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            if demo["expert"] in s.get("experts", {}):
                return int(s["max_steps"])
        return None

    def run_replay(self) -> dict:
        from polo.rl.demos import demo_files

        files = demo_files(self.replay_from)
        if not files:
            raise ConfigError("runner.replay_from", f"{self.replay_from}: no demonstration files")
        base = self.sim.episodes("train", self.episodes)
        by_id = {e.episode_id: e for e in base}
        mine = [f for i, f in enumerate(files) if i % self.num_shards == self.shard]
        todo = [f for f in mine if not (self.demo_dir / f.parent.name / f.name).exists()]
        if len(todo) < len(mine):
            log.info("demos: resuming replay, %d of %d files there", len(mine) - len(todo),
                     len(mine))
        new_steps, t0 = 0, time.perf_counter()
        bar = tqdm(todo, desc="replay", unit="ep", disable=not self.progress, dynamic_ncols=True)
        for f in bar:
            eid = f.stem
            near = eid.endswith("_near")
            ep = by_id.get(eid[: -len("_near")] if near else eid)
            if ep is None:
                raise ConfigError("runner.episodes", f"{f}: episode {eid} is not among the first "
                                  f"{self.episodes} train episodes; raise runner.episodes")
            if near:
                ep = self.sim.near_goal_episode(ep, *self.near_goal_distance)
                if ep is None or ep.episode_id != eid:
                    raise ConfigError("runner.near_goal_distance", f"{f}: no near-goal start in "
                                      f"{list(self.near_goal_distance)} m; use the distance it "
                                      "was recorded with")
            r = self.replay(f, ep)
            new_steps += int(r["steps"])
            bar.set_postfix(group=f.parent.name, steps=r["steps"])
        wall = time.perf_counter() - t0
        groups = sorted({f.parent.name for f in mine})
        summary = {"replay_from": str(self.replay_from), "obs_spec": self.spec.to_dict(),
                   "new_episodes": len(todo), "new_steps": new_steps, "wall_s": round(wall, 1),
                   "s_per_step": round(wall / new_steps, 4) if new_steps else None,
                   "experts": {}}
        for g in groups:
            summary["experts"][g] = files_summary(
                [self.demo_dir / g / f.name for f in mine if f.parent.name == g])
        self._write_summary(summary)
        log.info("demos: replayed %d files (%d steps) in %.0f s", len(todo), new_steps, wall)
        return summary

    def _write_summary(self, summary: dict) -> None:
        self.output_dir.mkdir(parents=True, exist_ok=True)
        p = self._summary_path()
        write_text_atomic(p, json.dumps(summary, indent=1))

    def _summary_path(self) -> Path:
        name = ("summary.json" if self.num_shards == 1
                else f"summary-{self.shard:03d}-of-{self.num_shards:03d}.json")
        return self.output_dir / name

    def run(self) -> dict:
        if self.replay_from is not None:
            return self.run_replay()
        eps = self.sim.episodes("train", self.episodes)
        if self.start == "near_goal":
            near = [self.sim.near_goal_episode(e, *self.near_goal_distance) for e in eps]
            if any(e is None for e in near):
                log.info("demos: %d of %d episodes have no start in runner.near_goal_distance; "
                         "skipped", sum(e is None for e in near), len(near))
            eps = [e for e in near if e is not None]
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
            n_new = new[x]["steps"]
            summary["experts"][self.key(x)] = {
                **files_summary([self.path(x, e.episode_id) for e in mine]),
                "new_episodes": new[x]["episodes"],
                "new_steps": n_new,
                "wall_s": round(wall[x], 2),
                "s_per_step": round(wall[x] / n_new, 4) if n_new else None,
            }
        self._write_summary(summary)
        for x, s in summary["experts"].items():
            log.info("demos %s: %d episodes (%d successful), %d steps, %d bytes", x,
                     s["episodes"], s["successful_episodes"], s["steps"], s["bytes"])
        return summary
