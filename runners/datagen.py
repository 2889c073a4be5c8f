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

import numpy as np
from tqdm.auto import tqdm

from polo.episode import episode_seed
from polo.errors import ConfigError, check_int, check_range
from polo.learning.features import (
    navigable_cells,
    path_cost_from_center,
    polonet_input,
    promising_neighbourhood,
)
from polo.learning.shards import read_shard, write_shard
from polo.provenance import code_version
from polo.results import write_text_atomic
from polo.rundir import safe_name
from polo.scoring.polo import check_delta_above_prior
from polo.types import Action, Percept, ScoringGrid, Task

log = logging.getLogger(__name__)

SPLITS = ("train", "val", "test")


def scorer_params(scorer) -> dict:
    """The scalar attributes of a scorer (its config; tuples of scalars such as
    ``elevation_deg`` as lists), for the index."""
    scalar = (int, float, str, bool, type(None))
    out = {"class": f"{type(scorer).__module__}.{type(scorer).__qualname__}"}
    for k, v in sorted(vars(scorer).items()):
        if k.startswith("_"):
            continue
        if isinstance(v, scalar):
            out[k] = v
        elif isinstance(v, (tuple, list)) and all(isinstance(e, scalar) for e in v):
            out[k] = list(v)
    return out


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
        agent_list = list(agents.values()) if isinstance(agents, dict) else list(agents or [])
        if agent_cycle:
            if not isinstance(agents, dict):
                raise ConfigError("runner.agent_cycle", "needs runner.agents as a name -> agent "
                                  "mapping")
            unknown = [k for k in agent_cycle if k not in agents]
            if unknown:
                raise ConfigError("runner.agent_cycle", f"unknown agent(s) {unknown}; "
                                  f"runner.agents has {sorted(agents)}")
            agent_list = [agents[k] for k in agent_cycle]
        if not agent_list:
            raise ConfigError("runner.agents", "need at least one agent to drive the rollouts")
        for a in agent_list:
            if not hasattr(a, "act") or not hasattr(a, "reset"):
                raise ConfigError("runner.agents", f"{type(a).__name__} is not an agent")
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
        self.label_stride, self.min_labels = int(label_stride), int(min_labels)
        self.label_cells = None if label_cells is None else int(label_cells)
        self.promising_cells = int(promising_cells)
        self.promising_radius = float(promising_radius)
        self.size = int(size)
        self.shard, self.num_shards, self.shard_size = int(shard), int(num_shards), int(shard_size)
        self.progress = progress
        self.config = config or {}
        self.seed = seed

    # -- files -----------------------------------------------------------------------------------
    def _index_path(self, split_dir: Path) -> Path:
        name = ("index.json" if self.num_shards == 1
                else f"index-{self.shard:03d}-of-{self.num_shards:03d}.json")
        return split_dir / name

    def _load_index(self, split_dir: Path) -> dict:
        p = self._index_path(split_dir)
        if p.exists():
            try:
                return json.loads(p.read_text())
            except ValueError:
                log.warning("%s is corrupt; rebuilding it from the shard files", p)
                return self._rebuild_index(split_dir)
        return {"shards": []}

    def _rebuild_index(self, split_dir: Path) -> dict:
        shards = []
        for f in sorted(split_dir.glob(f"shard-{self.shard:03d}-*.npz")):
            meta = read_shard(f, ("episode_id", "house_seed"))
            shards.append({"file": f.name, "pairs": len(meta["episode_id"]),
                           "episodes": sorted(set(meta["episode_id"].tolist())),
                           "houses": sorted(set(int(h) for h in meta["house_seed"]))})
        return {"shards": shards}

    def _write_index(self, split_dir: Path, split: str, index: dict) -> None:
        scorer = scorer_params(self.scorer)
        index.update({
            "split": split,
            "pairs": int(sum(s["pairs"] for s in index["shards"])),
            "houses": sorted({h for s in index["shards"] for h in s["houses"]}),
            "seeds": sorted({s_ for s in index["shards"] for s_ in s.get("seeds", [])}),
            "shard": self.shard,
            "num_shards": self.num_shards,
            "size": self.size,
            "episode_stride": self.episode_stride,
            "snapshot_every": self.snapshot_every,
            "max_steps": self.max_steps,
            "label_stride": self.label_stride,
            "label_cells": self.label_cells,
            "promising_cells": self.promising_cells,
            "promising_radius": self.promising_radius,
            "scorer": scorer,
            # what made the labels (read back by polo.learning.shards.read_label_config)
            "labels": {"scorer": scorer,
                       **({"protocol": self.config["protocol"]}
                          if "protocol" in self.config else {})},
            "agents": [getattr(a, "name", type(a).__name__) for a in self.agents],
            "code_version": code_version(),
            "config": self.config,
        })
        p = self._index_path(split_dir)
        write_text_atomic(p, json.dumps(index, indent=1, default=str))

    # -- one snapshot ----------------------------------------------------------------------------
    def label_candidates(self, grid: ScoringGrid, rng: np.random.Generator) -> np.ndarray:
        """The cells of one pair to label exactly: the ``label_stride`` lattice (random offset),
        or ``label_cells`` uniform draws; plus up to ``promising_cells`` draws near promising
        columns."""
        nav = navigable_cells(grid)
        if self.label_cells is None:  # the lattice (same cells as navigable_cells(stride=s))
            s = self.label_stride
            oy, ox = (int(v) for v in rng.integers(0, s, size=2))
            cand = nav[(nav[:, 0] % s == oy) & (nav[:, 1] % s == ox)]
        else:
            k = min(self.label_cells, len(nav))
            cand = nav[np.sort(rng.choice(len(nav), size=k, replace=False))] if k else nav
        if self.promising_cells and len(cand):
            near = promising_neighbourhood(grid, getattr(self.scorer, "delta", 0.05),
                                           self.promising_radius)
            pool = nav[near[nav[:, 0], nav[:, 1]]]
            if len(pool):
                k = min(self.promising_cells, len(pool))
                extra = pool[rng.choice(len(pool), size=k, replace=False)]
                cand = np.unique(np.vstack([cand, extra]), axis=0)
        return cand

    def make_pair(self, grid: ScoringGrid, rng: np.random.Generator) -> dict | None:
        """Input, exact labels on the chosen cells, mask and path cost of one crop."""
        cand = self.label_candidates(grid, rng)
        if len(cand) < self.min_labels:
            return None
        explore, exploit = self.scorer.sums(grid, cand)
        ny, nx = grid.state.shape[1:]
        label = np.zeros((2, ny, nx), np.float32)
        mask = np.zeros((ny, nx), bool)
        label[0, cand[:, 0], cand[:, 1]] = explore
        label[1, cand[:, 0], cand[:, 1]] = exploit
        mask[cand[:, 0], cand[:, 1]] = True
        return {"inputs": polonet_input(grid).astype(np.float16), "labels": label,
                "masks": mask, "path_cost": path_cost_from_center(grid)}

    # -- one episode -----------------------------------------------------------------------------
    def rollout(self, episode, agent) -> list[dict]:
        sim, det, mapper = self.sim, self.detector, self.mapper
        ep_seed = episode_seed(episode.episode_id, self.seed)
        rng = np.random.default_rng(ep_seed)
        obs = sim.reset(episode)
        task = Task(goal_category=episode.goal_category,
                    receptacle_category=episode.receptacle_category)
        det.reset(goal_category=episode.goal_category,
                  receptacle_category=episode.receptacle_category,
                  instance_categories=sim.house.instance_categories(), camera=sim.camera,
                  seed=ep_seed)
        mapper.reset(obs.pose, sim.camera, task)
        if hasattr(agent, "seed"):
            agent.seed(ep_seed)
        agent.reset(task, sim.camera)
        if getattr(agent, "needs_truth", False):
            agent.set_truth(sim.truth)
        uses_maps = bool(getattr(agent, "uses_maps", False))
        pairs = []
        for step in range(self.max_steps):
            detection = det(obs)
            mapper.update(obs, detection)
            if step % self.snapshot_every == 0:
                grid = mapper.scoring_grid(obs.pose.x, obs.pose.y, self.size)
                pair = self.make_pair(grid, rng)
                if pair is not None:
                    pair.update(house_seed=episode.house_seed, step=step,
                                pose=(obs.pose.x, obs.pose.y, obs.pose.yaw),
                                episode_id=episode.episode_id,
                                agent=getattr(agent, "name", type(agent).__name__))
                    pairs.append(pair)
            action = Action(agent.act(Percept(obs=obs, detection=detection,
                                              maps=mapper if uses_maps else None)))
            if action == Action.STOP:
                break
            obs = sim.step(action)
        return pairs

    # -- main ------------------------------------------------------------------------------------
    def _pack(self, split_dir: Path, split: str, index: dict, pending_dir: Path,
              force: bool) -> None:
        """Pack pending episodes into shards of ~shard_size pairs (all of them if ``force``)."""
        files = sorted(pending_dir.glob("*.npz"), key=lambda p: p.stat().st_mtime)
        group, n = [], 0
        for f in files:
            k = len(np.load(f, allow_pickle=False)["episode_id"])
            group.append(f)
            n += k
            if n >= self.shard_size:
                self._write_group(split_dir, split, index, group)
                group, n = [], 0
        if group and force:
            self._write_group(split_dir, split, index, group)

    def _write_group(self, split_dir: Path, split: str, index: dict, group: list[Path]) -> None:
        pairs = []
        for f in group:
            d = read_shard(f)
            pairs.extend({k: d[k][i] for k in d} for i in range(len(d["episode_id"])))
        number = len(index["shards"])
        name = f"shard-{self.shard:03d}-{number:05d}.npz"
        write_shard(split_dir / name, pairs)
        eps = sorted({str(p["episode_id"]) for p in pairs})
        index["shards"].append({
            "file": name, "pairs": len(pairs), "episodes": eps,
            "houses": sorted({int(p["house_seed"]) for p in pairs}),
            "seeds": sorted({episode_seed(e, self.seed) for e in eps}),
        })
        self._write_index(split_dir, split, index)
        for f in group:
            f.unlink()

    def run(self) -> dict:
        summary = {}
        for split, count in self.splits.items():
            summary[split] = self._run_split(split, count)
        (self.output_dir / "datagen_summary.json").write_text(json.dumps(summary, indent=1))
        return summary

    def _run_split(self, split: str, count: int) -> dict:
        split_dir = self.output_dir / split
        pending_dir = split_dir / f"pending-{self.shard:03d}"
        pending_dir.mkdir(parents=True, exist_ok=True)
        index = self._load_index(split_dir)
        done = {e for s in index["shards"] for e in s["episodes"]}
        done |= set(index.get("empty_episodes", []))
        pending = {f.stem for f in pending_dir.glob("*.npz")}
        eps = self.sim.episodes(split, count * self.episode_stride)[::self.episode_stride]
        mine = [(i, e) for i, e in enumerate(eps) if i % self.num_shards == self.shard]
        todo = [(i, e) for i, e in mine
                if e.episode_id not in done and safe_name(e.episode_id) not in pending]
        if len(todo) < len(mine):
            log.info("datagen %s: resuming, %d of %d episodes done", split,
                     len(mine) - len(todo), len(mine))
        t0 = time.time()
        bar = tqdm(todo, desc=f"datagen {split}", unit="ep", disable=not self.progress,
                   dynamic_ncols=True)
        new_pairs = 0
        for i, ep in bar:
            agent = self.agents[i % len(self.agents)]
            pairs = self.rollout(ep, agent)
            if pairs:
                write_shard(pending_dir / f"{safe_name(ep.episode_id)}.npz", pairs)
                new_pairs += len(pairs)
            else:  # remember it so a resume does not redo it
                index.setdefault("empty_episodes", []).append(ep.episode_id)
                self._write_index(split_dir, split, index)
            self._pack(split_dir, split, index, pending_dir, force=False)
            bar.set_postfix(pairs=new_pairs)
        self._pack(split_dir, split, index, pending_dir, force=True)
        if not index["shards"]:
            self._write_index(split_dir, split, index)
        if not any(pending_dir.iterdir()):
            pending_dir.rmdir()
        total = int(sum(s["pairs"] for s in index["shards"]))
        log.info("datagen %s: %d pairs (%d new) in %.0f s", split, total, new_pairs,
                 time.time() - t0)
        return {"pairs": total, "new_pairs": new_pairs, "episodes": len(mine),
                "seconds": time.time() - t0}
