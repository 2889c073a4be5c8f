"""``runner=eval``: run N episodes of an agent; write ``episodes.jsonl`` and ``summary.json``.

Resumable: finished episodes found in ``episodes.jsonl`` are skipped, so re-running the same
command after a crash loses at most the episode in flight. A run directory belongs to exactly one
resolved config and one code version:

* ``run_config.json`` holds the config; every record carries its hash (``config_hash``), so a
  directory whose config file is missing or corrupt is still checked record by record, and a
  different config pointed at it is refused instead of mixing results;
* every record carries ``code_hash`` (:func:`polo.provenance.source_hash`) and ``inputs``
  (:func:`polo.provenance.run_inputs`: the digests of the checkpoint or policy loaded, the
  numeric packages' versions, the render backend, the effective precision); resuming with other
  code or inputs is refused unless ``runner.accept_code_change=true``;
* an advisory lock (``.lock``) keeps a second process from appending to the same directory;
* ``run_request.json`` lists the episodes the latest command asked for, so the summary and the
  results table agree on which episodes count and the table can mark a run as incomplete.
"""

from __future__ import annotations

import json
import logging
import time
import traceback
from pathlib import Path

from tqdm.auto import tqdm

from polo.episode import StepProgressHook, run_episode
from polo.errors import (
    ConfigError,
    check_choice,
    check_int,
    check_range,
)
from polo.metrics.episode import METRIC_KEYS, aggregate
from polo.metrics.search import summarise as search_summary
from polo.metrics.sightings import GoalSightingHook
from polo.provenance import (
    code_version,
    config_hash,
    display_path,
    input_changes,
    record_inputs,
    run_inputs,
    runtime,
    source_hash,
    strip_config,
    unsharded_config_hash,
)
from polo.results import (
    append_jsonl,
    check_episodes,
    jsonable,
    read_episodes,
    read_records,
    write_text_atomic,
)
from polo.rundir import RunDirLock, other_code_line, results_write_error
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
        self._lock: RunDirLock | None = None

    # -- files -------------------------------------------------------------------------------
    @property
    def episodes_path(self) -> Path:
        return self.output_dir / "episodes.jsonl"

    def _claim_dir(self) -> list[dict]:
        """Lock the run dir, check that its episodes (if any) are this config's and this code's,
        store the config; return the episodes already recorded."""
        try:
            self.output_dir.mkdir(parents=True, exist_ok=True)
            self._lock = RunDirLock(self.output_dir)
            self._lock.acquire()
        except OSError as exc:
            raise results_write_error(self.output_dir, exc) from None
        where = display_path(self.output_dir)
        cfg_path = self.output_dir / "run_config.json"
        mine = strip_config(self.config)
        self._config_hash = config_hash(self.config)
        self._inputs = run_inputs(self.agent, self.sim, self.detector, self.mapper)
        if self.seed_records is not None and not self.episodes_path.exists():
            self._seed_from_records(self.seed_records)
        done, _ = read_episodes(self.episodes_path, repair=True)
        theirs = None
        if cfg_path.exists():
            try:
                theirs = strip_config(json.loads(cfg_path.read_text()))
            except ValueError:
                log.warning("%s: corrupt run_config.json; checking the records instead", where)
        if done:
            if theirs is not None and theirs != mine:
                raise ConfigError("hydra.run.dir", f"{where} holds results of a different "
                                  "config; choose another hydra.run.dir (results are never "
                                  "mixed or overwritten)")
            foreign = [r for r in done if r.get("config_hash") != self._config_hash]
            # legacy records without a hash are trusted only with a matching run_config.json
            if any(r.get("config_hash") is not None or theirs is None for r in foreign):
                raise ConfigError("hydra.run.dir", f"{where} holds {len(foreign)} episode(s) "
                                  "of another config (their config_hash differs); choose "
                                  "another hydra.run.dir (results are never mixed)")
            mine_code = source_hash()
            other = sorted({str(r.get("code_hash")) for r in done
                            if r.get("code_hash") != mine_code})
            if other and not self.accept_code_change:
                raise ConfigError("runner.accept_code_change",
                                  other_code_line(where, done, mine_code, seeded=False))
            changed = sorted({c for r in done
                              for c in input_changes(record_inputs(r), self._inputs)})
            if changed and not self.accept_code_change:
                raise ConfigError("runner.accept_code_change", f"{where} holds episodes run "
                                  f"with other inputs ({'; '.join(changed[:4])}"
                                  f"{'; ...' if len(changed) > 4 else ''}); resume in a new "
                                  "hydra.run.dir, or pass runner.accept_code_change=true to "
                                  "mix them")
        self._write_json("run_config.json", mine, sort_keys=True)
        return done

    def _seed_from_records(self, path: Path) -> None:
        """Copy the records of ``path`` that belong to this run into its empty episodes file."""
        if not path.is_file():
            log.info("runner.seed_records: %s not found; starting from scratch", path)
            return
        records = check_episodes(read_records(path), display_path(path))
        wanted = {e.episode_id for e in self._episode_list()}
        # published records carry the row's unsharded hash, so every shard finds its own
        ours = {self._config_hash, unsharded_config_hash(self.config)}
        mine = [{**r, "config_hash": self._config_hash} for r in records
                if r.get("config_hash") in ours and r.get("episode_id") in wanted]
        log.info("runner.seed_records: %d of %d records of %s belong to this run", len(mine),
                 len(records), display_path(path))
        here = source_hash()
        if not self.accept_code_change and any(r.get("code_hash") != here for r in mine):
            # refused before a record is copied: the run dir stays empty, the message exact
            raise ConfigError("runner.accept_code_change", other_code_line(
                f"runner.seed_records {display_path(path)}", mine, here, seeded=True))
        try:
            for r in mine:
                append_jsonl(self.episodes_path, r)
        except OSError as exc:
            raise results_write_error(self.output_dir, exc) from None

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
            if self._lock is not None:
                self._lock.release()

    def _run(self) -> dict:
        done = self._claim_dir()
        done_ids = {r["episode_id"] for r in done}
        todo_all = self._episode_list()
        wanted = {e.episode_id for e in todo_all}
        self._write_json("run_request.json", {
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
                self._record_finished(todo_all, done)
            for ep in bar:
                t0 = time.time()
                res = self._episode(ep, hooks)
                record = {**self.labels, "uses_beta": self.agent.uses_beta, **res,
                          "code_version": code_version(),
                          "code_hash": source_hash(), "config_hash": self._config_hash,
                          "inputs": self._inputs, "runtime": self._runtime,
                          "finished_at": t0}
                try:
                    append_jsonl(self.episodes_path, record)
                except OSError as exc:
                    raise results_write_error(self.output_dir, exc) from None
                results.append(record)
                if self.logger is not None:
                    self.logger.log({f"episode/{k}": float(record[k]) for k in METRIC_KEYS},
                                    step=len(results))
                s = sum(r["success"] for r in results) / len(results)
                bar.set_postfix(success=f"{s:.2f}", steps_s=f"{res['steps_per_s']:.0f}")
            summary = self.write_summary(results)
            m = summary["metrics"]
            n = len(results)
            episodes = f"{n} episode{'s' * (n != 1)}"
            print(f"{self.labels.get('agent', 'eval')}: {episodes} ({self.split}), "
                  f"success {100 * m['success']['mean']:.1f}%, SPL {m['spl']['mean']:.3f}; "
                  f"results in {display_path(self.output_dir)}/summary.json"
                  f"{self._also_written(results)}", flush=True)
            if self.logger is not None:
                flat = {f"summary/{k}": v["mean"] for k, v in summary["metrics"].items()
                        if isinstance(v, dict)}
                self.logger.log(flat)
                self.logger.log_table("episodes", [
                    {k: r.get(k) for k in ("episode_id", *METRIC_KEYS)} for r in results])
            return summary
        except BaseException:
            exit_code = 1
            try:
                write_text_atomic(self.output_dir / "error.txt", traceback.format_exc())
            except OSError:
                pass  # a full or read-only disk: the error itself is reported by the caller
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

    def _record_finished(self, episodes, done: list[dict]) -> None:
        """A recorder added to a run dir whose episodes are finished: re-run those that have no
        recording, to record them. Their records stay as they are (an episode re-runs the same
        on the same code and inputs; a re-run that differs is reported)."""
        where = getattr(self.recorder, "recording_path", None)
        by_id = {r["episode_id"]: r for r in done}
        missing = [e for e in episodes if e.episode_id in by_id and where is not None
                   and not where(e.episode_id).is_file()]
        if not missing:
            return
        log.info("recorder: %d finished episode(s) have no recording; re-running them to record "
                 "them (their records stay as they are)", len(missing))
        for ep in tqdm(missing, desc="recording finished episodes", unit="ep",
                       disable=not self.progress, dynamic_ncols=True):
            res = self._episode(ep)
            old = by_id[ep.episode_id]
            differ = [k for k in ("success", "steps", "path_length")
                      if abs(float(res[k]) - float(old.get(k, float("nan")))) > 1e-9]
            if differ:
                log.warning("%s re-ran differently from its record (%s): its recording shows "
                            "the re-run", ep.episode_id, ", ".join(differ))

    def _also_written(self, results: list[dict]) -> str:
        """The closing line's tail: where this run's recordings and its wandb run are."""
        out = []
        where = getattr(self.recorder, "recording_path", None)
        files = [where(r["episode_id"]) for r in results] if where is not None else []
        files = [f for f in files if f.is_file()]
        if files:
            n, folders = len(files), sorted({display_path(f.parent) for f in files})
            out.append(f"{n} recording{'s' * (n != 1)} in {', '.join(folders)}")
        wandb_dir = getattr(self.logger, "run_dir", None)
        if wandb_dir:
            out.append(f"wandb run {display_path(wandb_dir)}")
        return "".join(f"; {x}" for x in out)

    def _write_json(self, name: str, obj, sort_keys: bool = False) -> None:
        """Write ``obj`` as strict JSON (NaN -> null), atomically (tmp file + rename)."""
        try:
            write_text_atomic(self.output_dir / name, json.dumps(
                jsonable(obj), indent=1, sort_keys=sort_keys, default=str, allow_nan=False))
        except OSError as exc:
            raise results_write_error(self.output_dir, exc) from None

    def write_summary(self, results: list[dict]) -> dict:
        agg = aggregate(results)
        summary = {
            **self.labels,
            "split": self.split,
            "episodes": len(results),
            "shard": self.shard,
            "num_shards": self.num_shards,
            "metrics": agg,
            # outcomes (success / wrong STOP / gave up / timeout), stalls, explored area at steps
            # 250 / 500 / 1000, success by goal distance (polo.metrics.search)
            "search": search_summary(results),
            # convenience: plain means at top level
            **{k: agg[k]["mean"] for k in METRIC_KEYS},
            "code_version": code_version(),
            "code_hashes": sorted({str(r.get("code_hash")) for r in results}),
            "inputs": getattr(self, "_inputs", None),
            "config_hash": getattr(self, "_config_hash", None),
            "runtime": getattr(self, "_runtime", None) or runtime(self.agent),
            # records of another machine (precision, threads, CPU) in this summary
            "runtimes": [json.loads(t) for t in sorted({json.dumps(r["runtime"], sort_keys=True)
                                                        for r in results if r.get("runtime")})],
            "config": self.config,
        }
        self._write_json("summary.json", summary)
        return summary
