"""Episodes: the fixed splits, and the episodes of one given house.

* Splits (:meth:`EpisodeDataset.episodes`), deterministic: test is ``num_test_episodes`` episodes
  round-robin over the first ``num_test_houses`` solvable houses from seed 10000; val / train are
  ``episodes_per_house`` episodes per house from seeds 20000 / 100000. Unsolvable houses are
  skipped deterministically (the next seed takes their place).
* Episode ``index`` of a house draws, from its own seed, a (goal category, receptacle category)
  pair present in the house (pairs already used in that house last) whose success region is not
  empty, then a start cell at least ``min_start_distance`` of geodesic from the success region,
  among :meth:`EpisodeDataset.start_cells`, and a heading.
* Ground truth (:func:`polo.sim.truth.make_episode_truth`) is cached per house and goal pair.
"""

from __future__ import annotations

import dataclasses
import math
import zlib

import numpy as np
from tqdm.auto import tqdm

from polo.errors import ConfigError, PoloError, check_choice, check_range
from polo.sim.catalogue import OBJECT_CATEGORIES
from polo.sim.store import HouseState, HouseStore
from polo.sim.truth import make_episode_truth, navigability
from polo.sim.world import disc_clearance_sq
from polo.types import CameraSpec, EpisodeSpec, EpisodeTruth, House, Kind, Pose

SPLIT_SEED_BASE = {"test": 10_000, "val": 20_000, "train": 100_000}
# a split's house seeds stay below this, so no two splits ever share a house
SPLIT_SEED_END = {"test": 20_000, "val": 100_000, "train": 1_000_000}
PROGRESS_HOUSES = 50  # building more new houses than this shows a progress bar
DEFAULT_SPLIT_COUNT = {"val": 100, "train": 1000}


class EpisodeDataset:
    """The episodes of the houses in ``houses`` (see the module docstring); ``camera`` gives the
    height the success region is seen from."""

    def __init__(
        self,
        houses: HouseStore,
        *,
        camera: CameraSpec,
        success_distance: float,
        success_cells: str,
        min_start_distance: float,
        start_clearance: float,
        min_start_area: float,
        goal_categories: list[str] | None,
        num_test_houses: int,
        num_test_episodes: int,
        episodes_per_house: int,
    ):
        check_range("sim.success_distance", success_distance, 0.0, 10.0, lo_open=True)
        check_choice("sim.success_cells", success_cells, ("navigable", "any"))
        check_range("sim.min_start_distance", min_start_distance, 0.0)
        check_range("sim.start_clearance", start_clearance, houses.robot_radius, 2.0)
        check_range("sim.min_start_area", min_start_area, 0.0, 400.0)
        check_range("sim.num_test_houses", num_test_houses, 1)
        check_range("sim.num_test_episodes", num_test_episodes, 1)
        check_range("sim.episodes_per_house", episodes_per_house, 1)
        if goal_categories is not None:
            goal_categories = [str(c) for c in goal_categories]
            if not goal_categories:
                raise ConfigError("sim.goal_categories", "empty list; use null for all")
            for c in goal_categories:
                check_choice("sim.goal_categories", c, OBJECT_CATEGORIES)
        self.houses = houses
        self.camera = camera
        self.success_distance = float(success_distance)
        self.success_cells = success_cells
        self.min_start_distance = float(min_start_distance)
        self.start_clearance = float(start_clearance)
        self.min_start_area = float(min_start_area)
        self.goal_categories = tuple(goal_categories) if goal_categories else OBJECT_CATEGORIES
        self.num_test_houses = int(num_test_houses)
        self.num_test_episodes = int(num_test_episodes)
        self.episodes_per_house = int(episodes_per_house)
        self._split_houses: dict[str, list[int]] = {}

    def episodes(self, split: str, count: int | None = None) -> list[EpisodeSpec]:
        """The first ``count`` episodes of ``split`` (see the module docstring); by default the
        whole test split, 100 val or 1000 train episodes."""
        check_choice("split", split, tuple(SPLIT_SEED_BASE))
        if split == "test":
            total = self.num_test_episodes
            count = total if count is None else min(int(count), total)
            n_houses = self.num_test_houses
        else:
            count = DEFAULT_SPLIT_COUNT[split] if count is None else int(count)
            n_houses = -(-count // self.episodes_per_house)
            most = (SPLIT_SEED_END[split] - SPLIT_SEED_BASE[split]) * self.episodes_per_house
            if count > most:
                raise ConfigError("runner.episodes", f"{count} {split} episodes need more "
                                  f"houses than the split's seeds hold (at most {most}: "
                                  f"{self.episodes_per_house} per house, seeds "
                                  f"{SPLIT_SEED_BASE[split]}-{SPLIT_SEED_END[split] - 1})")
        if count <= 0:
            return []
        seeds = self._split_houses.setdefault(split, [])
        new_houses = max(0, n_houses - len(seeds))
        bar = tqdm(total=new_houses, desc=f"building {split} houses", unit="house",
                   disable=new_houses <= PROGRESS_HOUSES, mininterval=1.0, leave=False)
        out: dict[tuple[int, int], EpisodeSpec] = {}
        used: dict[int, set] = {}
        next_seed = SPLIT_SEED_BASE[split] + (
            seeds[-1] - SPLIT_SEED_BASE[split] + 1 if seeds else 0
        )
        for j in range(count):
            if split == "test":
                h, e = j % n_houses, j // n_houses
            else:
                h, e = j // self.episodes_per_house, j % self.episodes_per_house
            while True:
                while h >= len(seeds):
                    if next_seed >= SPLIT_SEED_END[split]:
                        raise ConfigError("runner.episodes", f"{count} {split} episodes need "
                                          f"houses beyond the split's last seed "
                                          f"({SPLIT_SEED_END[split] - 1})")
                    seeds.append(next_seed)
                    next_seed += 1
                    bar.update(1)
                ep = self._make_episode(split, seeds[h], e, used.setdefault(seeds[h], set()))
                if ep is not None:
                    break
                if e > 0:  # the house is solvable (episode 0 worked): reuse a pair
                    ep = self._make_episode(split, seeds[h], e)
                    break
                del seeds[h]  # unsolvable house: the next seed takes its place
            out[(h, e)] = ep
        bar.close()
        if split == "test":
            return [out[(j % n_houses, j // n_houses)] for j in range(count)]
        return [
            out[(j // self.episodes_per_house, j % self.episodes_per_house)] for j in range(count)
        ]

    def house_episodes(
        self, house_seed: int, count: int = 1, split: str = "custom"
    ) -> list[EpisodeSpec]:
        """``count`` episodes in one given house; PoloError if the house has none."""
        used: set[tuple[str, str]] = set()
        out = []
        for e in range(count):
            ep = self._make_episode(split, house_seed, e, used)
            if ep is None:
                break
            out.append(ep)
        if not out:
            raise PoloError(
                f"sim.seed={house_seed}: this house yields no solvable episode "
                f"(goal categories {list(self.goal_categories)}); try another seed"
            )
        return out

    def near_goal_episode(
        self, episode: EpisodeSpec, min_distance: float, max_distance: float
    ) -> EpisodeSpec | None:
        """``episode`` restarted close to its goal: same house, goal and receptacle, a start cell
        (among :meth:`start_cells`) at a geodesic in ``[min_distance, max_distance]`` m of the
        success region and a heading, drawn from the episode id (deterministic); the id gains
        ``_near``. None when no start cell is in range. For demonstrations of the last part of a
        search (approaching a seen object, then STOP), which whole episodes hold few of."""
        check_range("near_goal.min_distance", min_distance, 0.0)
        check_range("near_goal.max_distance", max_distance, min_distance, lo_open=True)
        st = self.houses.load(episode.house_seed)
        truth = self.episode_truth(episode)
        g = truth.geodesic
        ok = (st.navigable & np.isfinite(g) & (g >= min_distance) & (g <= max_distance)
              & self.start_cells(episode.house_seed))
        cells = np.flatnonzero(ok)
        if len(cells) == 0:
            return None
        rng = np.random.default_rng([zlib.crc32(episode.episode_id.encode()), 0x4E47])
        start, iy, ix = _start_pose(st, int(cells[rng.integers(len(cells))]), rng)
        return dataclasses.replace(episode, episode_id=f"{episode.episode_id}_near", start=start,
                                   shortest_path=float(g[iy, ix]))

    def goal_pairs(self, house: House) -> list[tuple[str, str]]:
        """(goal category, receptacle category) pairs present in a house, sorted."""
        pairs = {
            (i.category, house.instances[i.support_id].category)
            for i in house.instances.values()
            if i.kind == Kind.OBJECT and i.support_id >= 0 and i.category in self.goal_categories
        }
        return sorted(pairs)

    def start_cells(self, house_seed: int) -> np.ndarray:
        """Cells an episode may start from: at least ``start_clearance`` from every obstacle
        (the planner inflates obstacles by about the robot radius, so a start hugging a wall
        leaves it no free cell), in a connected region of such cells of at least
        ``min_start_area`` m^2 (no start in a pocket the agents cannot leave)."""
        from scipy import ndimage

        st = self.houses.load(house_seed)
        if st.start_ok is None:
            clear = navigability(st.compiled.house.obstacles, st.grid, self.start_clearance,
                                 st.floor)
            lab, _ = ndimage.label(clear, structure=np.ones((3, 3), bool))
            area = np.bincount(lab.ravel()) * st.grid.resolution ** 2
            big = area >= self.min_start_area
            big[0] = False
            st.start_ok = clear & big[lab]
        return st.start_ok

    def start_clearance_of(self, episode: EpisodeSpec) -> float:
        """Distance (m) from an episode's start to the nearest obstacle footprint."""
        st = self.houses.load(episode.house_seed)
        obs = np.asarray(st.compiled.house.obstacles, dtype=np.float64).reshape(-1, 4)
        if len(obs) == 0:
            return math.inf
        xy = np.array([[episode.start.x, episode.start.y]])
        return float(np.sqrt(disc_clearance_sq(xy, obs).min()))

    def episode_truth(self, episode: EpisodeSpec) -> EpisodeTruth:
        """The ground truth of ``episode`` (its goal instances must be in its house)."""
        st = self.houses.load(episode.house_seed)
        house = st.compiled.house
        for g in episode.goal_instance_ids:
            if g not in house.instances:
                raise PoloError(
                    f"episode {episode.episode_id}: goal instance {g} is not in "
                    f"house {episode.house_seed}"
                )
        truth = self._pair_truth(st, episode.goal_category, episode.receptacle_category)
        if truth is None or truth.goal_instance_ids != tuple(episode.goal_instance_ids):
            truth = self._truth(st, tuple(episode.goal_instance_ids), episode.receptacle_category)
        return truth

    def _make_episode(
        self, split: str, house_seed: int, index: int, used: set[tuple[str, str]] | None = None
    ) -> EpisodeSpec | None:
        """Episode ``index`` of house ``house_seed`` (see the module docstring), or None when no
        goal pair yields one; pairs in ``used`` are tried last, the chosen pair is added."""
        st = self.houses.load(house_seed)
        rng = np.random.default_rng([int(house_seed), int(index), 0xE9])
        pairs = self.goal_pairs(st.compiled.house)
        order = [pairs[k] for k in rng.permutation(len(pairs))]
        if used:
            order = [p for p in order if p not in used] + [p for p in order if p in used]
        for goal, recp in order:
            truth = self._pair_truth(st, goal, recp)
            if truth is None:
                continue
            ok = (
                st.navigable
                & np.isfinite(truth.geodesic)
                & (truth.geodesic >= self.min_start_distance)
            )
            cells = np.flatnonzero(ok)
            if len(cells) == 0:
                continue
            c = int(cells[rng.integers(len(cells))])
            start_ok = self.start_cells(house_seed).ravel()
            if not start_ok[c]:
                # redrawn among the starts agents can plan from (the first draw is kept when it
                # is one, so those episodes are unchanged)
                cells = cells[start_ok[cells]]
                if len(cells) == 0:
                    continue
                c = int(cells[rng.integers(len(cells))])
            start, iy, ix = _start_pose(st, c, rng)
            if used is not None:
                used.add((goal, recp))
            return EpisodeSpec(
                episode_id=f"{split}_h{house_seed}_e{index:03d}",
                split=split,
                house_seed=int(house_seed),
                goal_category=goal,
                receptacle_category=recp,
                start=start,
                goal_instance_ids=truth.goal_instance_ids,
                shortest_path=float(truth.geodesic[iy, ix]),
            )
        return None

    def _pair_truth(self, st: HouseState, goal: str, recp: str) -> EpisodeTruth | None:
        """The (cached) truth for all objects of category ``goal`` on a ``recp``; None when the
        house has none or none can be seen from a navigable cell."""
        key = (goal, recp)
        if key not in st.truths:
            house = st.compiled.house
            ids = tuple(
                i.instance_id
                for i in house.instances.values()
                if i.kind == Kind.OBJECT
                and i.category == goal
                and i.support_id >= 0
                and house.instances[i.support_id].category == recp
            )
            truth = None
            if ids:
                truth = self._truth(st, ids, recp)
                if not truth.success_region.any():
                    truth = None
            st.truths[key] = truth
        return st.truths[key]

    def _truth(self, st: HouseState, goal_ids: tuple[int, ...], recp: str) -> EpisodeTruth:
        return make_episode_truth(
            st.compiled,
            st.grid,
            st.navigable,
            st.floor,
            goal_ids,
            recp,
            self.camera,
            self.success_distance,
            self.success_cells,
        )


def _start_pose(st: HouseState, cell: int, rng: np.random.Generator) -> tuple[Pose, int, int]:
    """The start pose at flat grid ``cell`` with a heading drawn from ``rng``; and its (iy, ix)."""
    iy, ix = divmod(int(cell), st.grid.nx)
    x, y = st.grid.cell_to_world(iy, ix)
    return Pose(float(x), float(y), float(rng.uniform(-math.pi, math.pi))), iy, ix
