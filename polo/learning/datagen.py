"""POLoNet training pairs: the exact labels of one map crop, the episode hook that collects them
along a rollout, and one datagen job's files of a split (pending episodes, shards, index).

Used by ``runner=datagen`` (the pair format: :mod:`polo.learning.shards`).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np

from polo.episode import check_agent, episode_seed
from polo.errors import ConfigError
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
from polo.types import ScoringGrid, Task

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


def rollout_agents(agents, agent_cycle: list[str] | None) -> list:
    """The agents episodes take in turn: ``agents`` (list, or dict name -> agent) in order, or
    the keys ``agent_cycle`` names (repeats weight the mix); ConfigError if one is unknown or
    not an agent."""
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
        check_agent(a, "runner.agents")
    return agent_list


class PairLabeller:
    """The exact labels of one map crop: the ``scorer``'s exploration / exploitation sums at
    the ``label_stride`` lattice of navigable cells (random offset; when ``label_cells`` is
    None) or at ``label_cells`` uniform draws, plus up to ``promising_cells`` draws within
    ``promising_radius`` m of a promising column; crops with fewer than ``min_labels`` cells
    give no pair."""

    def __init__(self, scorer, *, label_stride: int, label_cells: int | None,
                 promising_cells: int, promising_radius: float, min_labels: int):
        self.scorer = scorer
        self.label_stride, self.min_labels = int(label_stride), int(min_labels)
        self.label_cells = None if label_cells is None else int(label_cells)
        self.promising_cells = int(promising_cells)
        self.promising_radius = float(promising_radius)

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


class PairCollector:
    """A :class:`polo.types.EpisodeHook` that turns the map around the robot into one pair
    (:meth:`PairLabeller.make_pair`, ``size`` cells) every ``snapshot_every`` steps (the first
    at step 0), from the map of the step's percept; :attr:`pairs` holds the episode's pairs.

    The label draws use a generator seeded with the episode's seed (salt ``seed``). Where the
    episode loop keeps no map (the agent uses none), the hook resets and updates ``mapper``
    itself from each percept, so every agent's rollout is mapped the same way."""

    def __init__(self, labeller: PairLabeller, *, mapper, camera, snapshot_every: int,
                 size: int, seed: int):
        self.labeller, self.mapper, self.camera = labeller, mapper, camera
        self.snapshot_every, self.size, self.seed = int(snapshot_every), int(size), seed
        self.pairs: list[dict] = []

    def start(self, ctx) -> None:
        self._episode = ctx.episode
        self._rng = np.random.default_rng(episode_seed(ctx.episode.episode_id, self.seed))
        self._maps_itself = ctx.mapper is None
        self._agent_name = ctx.agent.name
        self.pairs = []

    def step(self, step, percept, action, info) -> None:
        obs, ep, mapper = percept.obs, self._episode, self.mapper
        if self._maps_itself:
            if step == 0:
                mapper.reset(obs.pose, self.camera, Task(
                    goal_category=ep.goal_category, receptacle_category=ep.receptacle_category))
            mapper.update(obs, percept.detection)
        if step % self.snapshot_every:
            return
        grid = mapper.scoring_grid(obs.pose.x, obs.pose.y, self.size)
        pair = self.labeller.make_pair(grid, self._rng)
        if pair is not None:
            pair.update(house_seed=ep.house_seed, step=step,
                        pose=(obs.pose.x, obs.pose.y, obs.pose.yaw),
                        episode_id=ep.episode_id, agent=self._agent_name)
            self.pairs.append(pair)

    def end(self, result: dict) -> dict:
        return {}


class SplitStore:
    """One datagen job's files of one split under ``split_dir``: finished episodes pending in
    ``pending-JJJ/``, compressed shards ``shard-JJJ-NNNNN.npz`` of about ``shard_size`` pairs
    and the job's index (``index.json``, or ``index-JJJ-of-KKK.json`` with several jobs).
    ``fields()`` gives the index's description of the run (after its counts; ``seed`` is the
    salt of the episode seeds it lists)."""

    def __init__(self, split_dir: Path, split: str, *, shard: int, num_shards: int,
                 shard_size: int, seed: int, fields: Callable[[], dict], config: dict):
        self.split_dir, self.split = Path(split_dir), split
        self.shard, self.num_shards, self.shard_size = shard, num_shards, shard_size
        self.seed, self.fields, self.config = seed, fields, config
        self.pending_dir = self.split_dir / f"pending-{shard:03d}"
        self.index = {"shards": []}

    @property
    def index_path(self) -> Path:
        name = ("index.json" if self.num_shards == 1
                else f"index-{self.shard:03d}-of-{self.num_shards:03d}.json")
        return self.split_dir / name

    def open(self) -> None:
        """Create the pending directory; load the index (rebuilt from the shards if corrupt)."""
        self.pending_dir.mkdir(parents=True, exist_ok=True)
        p = self.index_path
        if p.exists():
            try:
                self.index = json.loads(p.read_text())
            except ValueError:
                log.warning("%s is corrupt; rebuilding it from the shard files", p)
                self.index = self._rebuild_index()
        else:
            self.index = {"shards": []}

    def _rebuild_index(self) -> dict:
        shards = []
        for f in sorted(self.split_dir.glob(f"shard-{self.shard:03d}-*.npz")):
            meta = read_shard(f, ("episode_id", "house_seed"))
            shards.append({"file": f.name, "pairs": len(meta["episode_id"]),
                           "episodes": sorted(set(meta["episode_id"].tolist())),
                           "houses": sorted(set(int(h) for h in meta["house_seed"]))})
        return {"shards": shards}

    def todo(self, numbered: list[tuple[int, object]]) -> list[tuple[int, object]]:
        """The ``(i, episode)`` of ``numbered`` neither in a shard, recorded as empty nor
        pending."""
        index = self.index
        done = {e for s in index["shards"] for e in s["episodes"]}
        done |= set(index.get("empty_episodes", []))
        pending = {f.stem for f in self.pending_dir.glob("*.npz")}
        return [(i, e) for i, e in numbered
                if e.episode_id not in done and safe_name(e.episode_id) not in pending]

    @property
    def pairs(self) -> int:
        return int(sum(s["pairs"] for s in self.index["shards"]))

    def write_index(self) -> None:
        index = self.index
        index.update({
            "split": self.split,
            "pairs": self.pairs,
            "houses": sorted({h for s in index["shards"] for h in s["houses"]}),
            "seeds": sorted({s_ for s in index["shards"] for s_ in s.get("seeds", [])}),
            "shard": self.shard,
            "num_shards": self.num_shards,
            **self.fields(),
            "code_version": code_version(),
            "config": self.config,
        })
        write_text_atomic(self.index_path, json.dumps(index, indent=1, default=str))

    def add_episode(self, episode_id: str, pairs: list[dict]) -> None:
        """Write a finished episode's pairs to pending (or record it as empty, so a resume
        does not redo it) and pack full shards."""
        if pairs:
            write_shard(self.pending_dir / f"{safe_name(episode_id)}.npz", pairs)
        else:
            self.index.setdefault("empty_episodes", []).append(episode_id)
            self.write_index()
        self.pack(force=False)

    def close(self) -> None:
        """Pack what is pending; write the index of a split without shards; remove an empty
        pending directory."""
        self.pack(force=True)
        if not self.index["shards"]:
            self.write_index()
        if not any(self.pending_dir.iterdir()):
            self.pending_dir.rmdir()

    def pack(self, force: bool) -> None:
        """Pack pending episodes into shards of ~shard_size pairs (all of them if ``force``)."""
        files = sorted(self.pending_dir.glob("*.npz"), key=lambda p: p.stat().st_mtime)
        group, n = [], 0
        for f in files:
            k = len(np.load(f, allow_pickle=False)["episode_id"])
            group.append(f)
            n += k
            if n >= self.shard_size:
                self._write_group(group)
                group, n = [], 0
        if group and force:
            self._write_group(group)

    def _write_group(self, group: list[Path]) -> None:
        pairs = []
        for f in group:
            d = read_shard(f)
            pairs.extend({k: d[k][i] for k in d} for i in range(len(d["episode_id"])))
        number = len(self.index["shards"])
        name = f"shard-{self.shard:03d}-{number:05d}.npz"
        write_shard(self.split_dir / name, pairs)
        eps = sorted({str(p["episode_id"]) for p in pairs})
        self.index["shards"].append({
            "file": name, "pairs": len(pairs), "episodes": eps,
            "houses": sorted({int(p["house_seed"]) for p in pairs}),
            "seeds": sorted({episode_seed(e, self.seed) for e in eps}),
        })
        self.write_index()
        for f in group:
            f.unlink()
