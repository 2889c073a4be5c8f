"""``runner=datagen``: POLoNet training pairs from agent rollouts, labelled with exact POLo.

For each split in ``splits`` (train / val / test; the simulator's splits use disjoint houses) the
runner rolls out episodes with a round-robin mix of ``agents`` (so the maps look like what agents
see), updates the mapper at every step, and every ``snapshot_every`` steps turns the map around
the robot into one pair (format: :mod:`polo.learning.shards`): the POLoNet input, the exact
exploration / exploitation sums of the ``scorer`` at the navigable cells of the crop (every
``label_stride``-th cell in each direction, lattice offset drawn per pair; 1 = dense), their mask
and the geodesic path cost from the robot (for decision-regret evaluation; not part of the label).

Resumable: each finished episode is written at once to ``<split>/pending/``; pending episodes are
packed into compressed shards of about ``shard_size`` pairs and recorded in the split's index.
Re-running the same command skips episodes already in a shard or pending, so a crash loses at
most the episode in flight. ``shard``/``num_shards`` split the episodes over several jobs writing
into the same ``output_dir`` (each job owns its own shard files and index).
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

from tqdm.auto import tqdm

from polo.episode import run_episode
from polo.errors import ConfigError, check_int, check_range
from polo.learning.datagen import (
    SPLITS,
    PairCollector,
    PairLabeller,
    SplitStore,
    rollout_agents,
    scorer_params,
)
from polo.rundir import ShardDir
from polo.scoring.polo import check_delta_above_prior

log = logging.getLogger(__name__)

# the coverage metrics of the episode loop (not stored: a rollout keeps only its pairs)
CHECKED_DISTANCE = 1.5


class DatagenRunner:
    """Generate POLoNet pairs.

    Args:
        sim, detector, mapper: the instantiated components.
        scorer: the exact POLo scorer (``sums(grid, candidates)``) that labels the pairs.
        agents: agents driving the rollouts (list, or dict name -> agent); episode ``i`` of a
            split uses agent ``i % len(agents)``.
        output_dir: data directory; split ``s`` goes to ``output_dir/s``.
        splits: episodes per split, e.g. ``{train: 40, val: 4, test: 8}`` (0 or absent: skip).
        episode_stride: use every ``episode_stride``-th episode of the split (the simulator lists
            several episodes per house in a row: a stride spreads the rollouts over more houses).
        snapshot_every: steps between snapshots (the first at step 0).
        max_steps: episode length limit for the rollouts.
        label_stride: label every ``label_stride``-th navigable cell along y and x (1 = dense);
            used when ``label_cells`` is None.
        label_cells: label this many navigable cells drawn uniformly per pair (the paper's 150;
            None = the ``label_stride`` lattice). Sparse labels buy more pairs per CPU second.
        promising_cells: additionally label up to this many navigable cells within
            ``promising_radius`` metres of a promising column (a voxel with p >= the scorer's
            delta), where the exploitation term and hence beta decide the goal.
        promising_radius: metres (horizontal) around promising columns.
        agent_cycle: the order in which episodes take agents, as keys of ``agents`` (repeats
            weight the mix; None = every agent once, in order).
        min_labels: snapshots with fewer labelled cells are skipped.
        size: crop side in cells (192).
        shard, num_shards: this job runs episodes ``i`` with ``i % num_shards == shard``.
        shard_size: pairs per compressed shard (approximate: shards end at episode boundaries).
        progress: tqdm progress bar.
        config: the resolved config (stored in the index).
    """

    def __init__(
        self,
        *,
        sim,
        detector,
        mapper,
        scorer,
        agents,
        output_dir: str,
        splits: dict[str, int],
        episode_stride: int,
        snapshot_every: int,
        max_steps: int,
        label_stride: int,
        label_cells: int | None,
        promising_cells: int,
        promising_radius: float,
        agent_cycle: list[str] | None,
        min_labels: int,
        size: int,
        shard: int,
        num_shards: int,
        shard_size: int,
        progress: bool,
        seed: int,
        config: dict | None = None,
    ):
        splits = {str(k): int(v) for k, v in dict(splits).items() if v}
        for k, v in splits.items():
            if k not in SPLITS:
                raise ConfigError("runner.splits", f"unknown split {k!r}; choose from {SPLITS}")
            check_range(f"runner.splits.{k}", v, 0)
        if not splits:
            raise ConfigError("runner.splits", "no split has any episodes")
        agent_list = rollout_agents(agents, agent_cycle)
        if not hasattr(scorer, "sums"):
            raise ConfigError("runner.scorer", f"{type(scorer).__name__} has no sums(); use the "
                              "exact POLo scorer (scorer=polo)")
        if mapper is not None:
            check_delta_above_prior(scorer, mapper.p0, "runner.scorer.delta")
        check_range("runner.episode_stride", episode_stride, 1)
        check_range("runner.snapshot_every", snapshot_every, 1)
        max_steps = check_int("runner.max_steps", max_steps, 1)
        check_range("runner.label_stride", label_stride, 1, 32)
        check_range("runner.min_labels", min_labels, 1)
        if label_cells is not None:
            check_range("runner.label_cells", label_cells, 1)
        check_range("runner.promising_cells", promising_cells, 0)
        check_range("runner.promising_radius", promising_radius, 0)
        check_range("runner.size", size, 16)
        num_shards = check_int("runner.num_shards", num_shards, 1)
        shard = check_int("runner.shard", shard, 0, num_shards - 1)
        shard_size = check_int("runner.shard_size", shard_size, 1)
        self.sim, self.detector, self.mapper, self.scorer = sim, detector, mapper, scorer
        self.agents = agent_list
        self.output_dir = Path(output_dir)
        self.splits = splits
        self.episode_stride = int(episode_stride)
        self.snapshot_every, self.max_steps = int(snapshot_every), int(max_steps)
        self.labeller = PairLabeller(scorer, label_stride=label_stride, label_cells=label_cells,
                                     promising_cells=promising_cells,
                                     promising_radius=promising_radius, min_labels=min_labels)
        self.size = int(size)
        self.shard, self.num_shards, self.shard_size = int(shard), int(num_shards), int(shard_size)
        self.progress = progress
        self.config = config or {}
        self.seed = seed

    def index_fields(self) -> dict:
        """What the index records of this run (after its counts)."""
        lab = self.labeller
        scorer = scorer_params(self.scorer)
        return {
            "size": self.size,
            "episode_stride": self.episode_stride,
            "snapshot_every": self.snapshot_every,
            "max_steps": self.max_steps,
            "label_stride": lab.label_stride,
            "label_cells": lab.label_cells,
            "promising_cells": lab.promising_cells,
            "promising_radius": lab.promising_radius,
            "scorer": scorer,
            # what made the labels (read back by polo.learning.shards.read_label_config)
            "labels": {"scorer": scorer,
                       **({"protocol": self.config["protocol"]}
                          if "protocol" in self.config else {})},
            "agents": [getattr(a, "name", type(a).__name__) for a in self.agents],
        }

    def rollout(self, episode, agent) -> list[dict]:
        """The pairs of one episode driven by ``agent``."""
        hook = PairCollector(self.labeller, mapper=self.mapper, camera=self.sim.camera,
                             snapshot_every=self.snapshot_every, size=self.size, seed=self.seed)
        run_episode(sim=self.sim, detector=self.detector, mapper=self.mapper, agent=agent,
                    episode=episode, checked_distance=CHECKED_DISTANCE,
                    max_steps=self.max_steps, seed=self.seed, hooks=(hook,))
        return hook.pairs

    def run(self) -> dict:
        summary = {}
        with ShardDir(self.output_dir, shard=self.shard, num_shards=self.num_shards):
            for split, count in self.splits.items():
                summary[split] = self._run_split(split, count)
            (self.output_dir / "datagen_summary.json").write_text(json.dumps(summary, indent=1))
        return summary

    def _run_split(self, split: str, count: int) -> dict:
        store = SplitStore(self.output_dir / split, split, shard=self.shard,
                           num_shards=self.num_shards, shard_size=self.shard_size,
                           seed=self.seed, fields=self.index_fields, config=self.config)
        store.open()
        eps = self.sim.episodes(split, count * self.episode_stride)[::self.episode_stride]
        mine = [(i, e) for i, e in enumerate(eps) if i % self.num_shards == self.shard]
        todo = store.todo(mine)
        if len(todo) < len(mine):
            log.info("datagen %s: resuming, %d of %d episodes done", split,
                     len(mine) - len(todo), len(mine))
        t0 = time.time()
        bar = tqdm(todo, desc=f"datagen {split}", unit="ep", disable=not self.progress,
                   dynamic_ncols=True)
        new_pairs = 0
        for i, ep in bar:
            pairs = self.rollout(ep, self.agents[i % len(self.agents)])
            store.add_episode(ep.episode_id, pairs)
            new_pairs += len(pairs)
            bar.set_postfix(pairs=new_pairs)
        store.close()
        total = store.pairs
        log.info("datagen %s: %d pairs (%d new) in %.0f s", split, total, new_pairs,
                 time.time() - t0)
        return {"pairs": total, "new_pairs": new_pairs, "episodes": len(mine),
                "seconds": time.time() - t0}
