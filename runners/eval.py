"""``runner=eval``: run N episodes of an agent; write ``episodes.jsonl`` and ``summary.json``.

Resumable: finished episodes found in ``episodes.jsonl`` are skipped, so re-running the same
command after a crash loses at most the episode in flight. The run directory belongs to exactly
one resolved config and one code version (:class:`polo.rundir.RunDir`: the config and code checks,
the lock, ``run_request.json``); every record carries ``inputs``
(:func:`polo.provenance.run_inputs`: the digests of the checkpoint or policy loaded, the numeric
packages' versions, the render backend, the effective precision). Records, summary and closing
line are made by :mod:`polo.evaluation`.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from tqdm.auto import tqdm

from polo.episode import StepProgressHook, check_agent, run_episode
from polo.errors import ConfigError, check_choice, check_int, check_range
from polo.evaluation import closing_line, episode_record, eval_summary, record_finished
from polo.metrics.episode import METRIC_KEYS
from polo.metrics.sightings import GoalSightingHook
from polo.provenance import run_inputs, runtime
from polo.rundir import RunDir
from polo.scoring.polo import check_delta_above_prior
from polo.trace import TraceHook

log = logging.getLogger(__name__)

class EvalRunner:
    """Evaluate one agent configuration on a split.

    Args:
        sim, detector, mapper, agent: the instantiated components.
        recorder: optional per-episode recorder (``recorder=none`` gives None).
        logger: optional experiment logger.
        output_dir: the Hydra run directory; all files go here.
        split: which episode split to run ("train", "val", "test").
        episodes: how many episodes of the split (None = all of it).
        shard, num_shards: run only episodes ``i`` with ``i % num_shards == shard``.
        max_steps: override of the simulator's step limit (None = the simulator's).
        labels: names written into every record (agent, beta, detector).
        config: the resolved config, stored with the results.
        accept_code_change: resume a run dir whose episodes came from other code (a different
            ``code_hash``) instead of refusing; the summary then lists every code hash.
        seed_records: records (``episodes*.jsonl.gz`` or ``.jsonl``, e.g. committed published
            results) that an empty run dir starts from: those of this config (same
            ``config_hash``) and of this run's episodes are copied in, then the run resumes as
            from its own records (so other code is refused unless ``accept_code_change``). A
            missing file starts the run from scratch.
        trace: write a step trace of every episode run (``<run dir>/traces/``,
            :mod:`polo.trace`); it changes no result.
    """

    def __init__(
        self,
        *,
        sim,
        detector,
        agent,
        mapper,
        recorder,
        logger,
        output_dir: str,
        split: str,
        episodes: int | None,
        shard: int,
        num_shards: int,
        max_steps: int | None,
        checked_distance: float,
        progress: bool,
        labels: dict | None,
        seed: int,
        accept_code_change: bool,
        seed_records: str | None,
        trace: bool,
        config: dict | None = None,
    ):
        check_choice("runner.split", split, ("train", "val", "test"))
        if episodes is not None:
            episodes = check_int("runner.episodes", episodes, 1)
        num_shards = check_int("runner.num_shards", num_shards, 1)
        shard = check_int("runner.shard", shard, 0, num_shards - 1)
        if max_steps is not None:
            max_steps = check_int("runner.max_steps", max_steps, 1)
        check_range("runner.checked_distance", checked_distance, 0, lo_open=True)
        if not isinstance(getattr(agent, "uses_beta", None), bool):
            who = type(getattr(agent, "scorer", None) or agent).__name__
            raise ConfigError("agent", f"{who} does not say whether beta changes its decisions: "
                              "give it a bool uses_beta (the Agent / Scorer protocol)")
        check_agent(agent)
        if mapper is not None and getattr(agent, "scorer", None) is not None:
            check_delta_above_prior(agent.scorer, mapper.p0)
        self.sim, self.detector, self.mapper, self.agent = sim, detector, mapper, agent
        self.recorder, self.logger = recorder, logger
        self.output_dir = Path(output_dir)
        self.split, self.episodes = split, episodes
        self.shard, self.num_shards = shard, num_shards
        self.max_steps, self.checked_distance = max_steps, checked_distance
        self.progress = progress
        self.labels = dict(labels or {})
        self.config = config or {}
        self.seed = seed
        self.accept_code_change = bool(accept_code_change)
        self.seed_records = None if seed_records in (None, "") else Path(seed_records)
        self.trace = bool(trace)
        self._dir: RunDir | None = None

    def _episode_list(self):
        eps = self.sim.episodes(self.split, self.episodes)
        if self.episodes is not None and len(eps) < self.episodes:
            raise ConfigError("runner.episodes", f"{self.episodes} requested but the "
                              f"{self.split} split has {len(eps)} episodes")
        return [e for i, e in enumerate(eps) if i % self.num_shards == self.shard]

    # -- main --------------------------------------------------------------------------------
    def run(self) -> dict:
        try:
            return self._run()
        finally:
            if self._dir is not None:
                self._dir.release()

    def _run(self) -> dict:
        rd = self._dir = RunDir(self.output_dir, config=self.config,
                                accept_code_change=self.accept_code_change)
        rd.lock()
        self._inputs = run_inputs(self.agent, self.sim, self.detector, self.mapper)
        done = rd.claim(self._inputs, seed_records=self.seed_records,
                        wanted=lambda: {e.episode_id for e in self._episode_list()})
        done_ids = {r["episode_id"] for r in done}
        todo_all = self._episode_list()
        wanted = {e.episode_id for e in todo_all}
        rd.write_json("run_request.json", {
            "split": self.split, "shard": self.shard, "num_shards": self.num_shards,
            "episodes": self.episodes, "episode_ids": [e.episode_id for e in todo_all]})
        todo = [e for e in todo_all if e.episode_id not in done_ids]
        self._runtime = runtime(self.agent)
        if done_ids & wanted:
            log.info("resuming: %d of %d episodes already done", len(done_ids & wanted),
                     len(todo_all))
        if self.logger is not None:
            self.logger.start(name=self.output_dir.name, config=self.config,
                              output_dir=str(self.output_dir), group=self.labels.get("agent"))
            if done_ids & wanted:
                log.info("logger: %d episode(s) finished before this run; the logger gets them "
                         "in the summary and the episodes table, per-episode steps only for the "
                         "episodes run now", len(done_ids & wanted))
        exit_code = 0
        try:
            bar = tqdm(todo, desc=f"eval {self.labels.get('agent', '')}", unit="ep",
                       disable=not self.progress, dynamic_ncols=True)
            results = [r for r in done if r["episode_id"] in wanted]
            hooks = (GoalSightingHook(),
                     *((TraceHook(self.output_dir / "traces"),) if self.trace else ()),
                     *((StepProgressHook(bar),) if self.progress else ()))
            if self.recorder is not None:
                record_finished(todo_all, done, self.recorder, self._episode,
                                progress=self.progress)
            for ep in bar:
                t0 = time.time()
                res = self._episode(ep, hooks)
                record = episode_record(res, labels=self.labels, uses_beta=self.agent.uses_beta,
                                        config_hash=rd.config_hash, inputs=self._inputs,
                                        runtime=self._runtime, finished_at=t0)
                rd.append(record)
                results.append(record)
                if self.logger is not None:
                    self.logger.log({f"episode/{k}": float(record[k]) for k in METRIC_KEYS},
                                    step=len(results))
                s = sum(r["success"] for r in results) / len(results)
                bar.set_postfix(success=f"{s:.2f}", steps_s=f"{res['steps_per_s']:.0f}")
            summary = self.write_summary(results)
            print(closing_line(self.labels.get("agent", "eval"), self.split, summary, results,
                               self.output_dir, self.recorder, self.logger), flush=True)
            if self.logger is not None:
                flat = {f"summary/{k}": v["mean"] for k, v in summary["metrics"].items()
                        if isinstance(v, dict)}
                self.logger.log(flat)
                self.logger.log_table("episodes", [
                    {k: r.get(k) for k in ("episode_id", *METRIC_KEYS)} for r in results])
            return summary
        except BaseException:
            exit_code = 1
            rd.write_error()
            raise
        finally:
            if self.logger is not None:
                self.logger.finish(exit_code)

    def _episode(self, episode, hooks: tuple = ()) -> dict:
        """One episode of this run's components and settings (:func:`run_episode`)."""
        return run_episode(
            sim=self.sim, detector=self.detector, mapper=self.mapper, agent=self.agent,
            episode=episode, recorder=self.recorder, max_steps=self.max_steps,
            checked_distance=self.checked_distance, seed=self.seed, hooks=hooks)

    def write_summary(self, results: list[dict]) -> dict:
        """Write ``summary.json`` of ``results`` (:func:`polo.evaluation.eval_summary`)."""
        rd = self._dir or RunDir(self.output_dir, config=self.config,
                                 accept_code_change=self.accept_code_change)
        summary = eval_summary(
            results, labels=self.labels, split=self.split, shard=self.shard,
            num_shards=self.num_shards, inputs=getattr(self, "_inputs", None),
            config_hash=rd.config_hash if self._dir is not None else None,
            runtime=getattr(self, "_runtime", None) or runtime(self.agent), config=self.config)
        rd.write_json("summary.json", summary)
        return summary
