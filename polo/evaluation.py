"""The parts of an evaluation run (``runner=eval``) between the episode loop and the files: the
record of a finished episode, the run's ``summary.json``, its closing line, and re-running finished
episodes that a recorder added later has not recorded."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable

from tqdm.auto import tqdm

from polo.metrics.episode import METRIC_KEYS, aggregate
from polo.metrics.search import summarise as search_summary
from polo.provenance import code_version, display_path, source_hash

log = logging.getLogger(__name__)


def episode_record(result: dict, *, labels: dict, uses_beta: bool, config_hash: str,
                   inputs: dict, runtime: dict, finished_at: float) -> dict:
    """The line ``episodes.jsonl`` gets for one episode: the run's labels, the episode's
    :func:`polo.episode.run_episode` result, and the code, config, inputs and runtime it ran
    with."""
    return {**labels, "uses_beta": uses_beta, **result, "code_version": code_version(),
            "code_hash": source_hash(), "config_hash": config_hash, "inputs": inputs,
            "runtime": runtime, "finished_at": finished_at}


def eval_summary(results: list[dict], *, labels: dict, split: str, shard: int, num_shards: int,
                 inputs: dict | None, config_hash: str | None, runtime: dict,
                 config: dict) -> dict:
    """``summary.json`` of the records ``results``: metric aggregates, search outcomes, plain
    means at top level, and the code, inputs and runtimes they came from."""
    agg = aggregate(results)
    return {
        **labels,
        "split": split,
        "episodes": len(results),
        "shard": shard,
        "num_shards": num_shards,
        "metrics": agg,
        # outcomes (success / wrong STOP / gave up / timeout), stalls, explored area at steps
        # 250 / 500 / 1000, success by goal distance (polo.metrics.search)
        "search": search_summary(results),
        # convenience: plain means at top level
        **{k: agg[k]["mean"] for k in METRIC_KEYS},
        "code_version": code_version(),
        "code_hashes": sorted({str(r.get("code_hash")) for r in results}),
        "inputs": inputs,
        "config_hash": config_hash,
        "runtime": runtime,
        # records of another machine (precision, threads, CPU) in this summary
        "runtimes": [json.loads(t) for t in sorted({json.dumps(r["runtime"], sort_keys=True)
                                                    for r in results if r.get("runtime")})],
        "config": config,
    }


def closing_line(name: str, split: str, summary: dict, results: list[dict], run_dir,
                 recorder, logger) -> str:
    """The line an eval run ends with: episodes, success, SPL, where the summary is, and where
    this run's recordings and its wandb run are."""
    m = summary["metrics"]
    n = len(results)
    episodes = f"{n} episode{'s' * (n != 1)}"
    return (f"{name}: {episodes} ({split}), success {100 * m['success']['mean']:.1f}%, SPL "
            f"{m['spl']['mean']:.3f}; results in {display_path(run_dir)}/summary.json"
            f"{_also_written(results, recorder, logger)}")


def _also_written(results: list[dict], recorder, logger) -> str:
    out = []
    where = getattr(recorder, "recording_path", None)
    files = [where(r["episode_id"]) for r in results] if where is not None else []
    files = [f for f in files if f.is_file()]
    if files:
        n, folders = len(files), sorted({display_path(f.parent) for f in files})
        out.append(f"{n} recording{'s' * (n != 1)} in {', '.join(folders)}")
    wandb_dir = getattr(logger, "run_dir", None)
    if wandb_dir:
        out.append(f"wandb run {display_path(wandb_dir)}")
    return "".join(f"; {x}" for x in out)


def record_finished(episodes, done: list[dict], recorder, run: Callable[[object], dict], *,
                    progress: bool) -> None:
    """A recorder added to a run dir whose episodes are finished: re-run (``run(episode)``) those
    of ``episodes`` that have no recording, to record them. Their records stay as they are (an
    episode re-runs the same on the same code and inputs; a re-run that differs is reported)."""
    where = getattr(recorder, "recording_path", None)
    by_id = {r["episode_id"]: r for r in done}
    missing = [e for e in episodes if e.episode_id in by_id and where is not None
               and not where(e.episode_id).is_file()]
    if not missing:
        return
    log.info("recorder: %d finished episode(s) have no recording; re-running them to record "
             "them (their records stay as they are)", len(missing))
    for ep in tqdm(missing, desc="recording finished episodes", unit="ep",
                   disable=not progress, dynamic_ncols=True):
        res = run(ep)
        old = by_id[ep.episode_id]
        differ = [k for k in ("success", "steps", "path_length")
                  if abs(float(res[k]) - float(old.get(k, float("nan")))) > 1e-9]
        if differ:
            log.warning("%s re-ran differently from its record (%s): its recording shows "
                        "the re-run", ep.episode_id, ", ".join(differ))
