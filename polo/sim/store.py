"""The simulator's houses by seed: generated (or registered by hand) and compiled once, with their
navigability grid, in a small least-recently-used cache.

A :class:`HouseState` also caches what episodes derive from its house (ground truth per goal
pair, start cells); :class:`polo.sim.episodes.EpisodeDataset` fills those in, so they are dropped
with the house.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from polo.errors import check_range
from polo.sim.house import HouseParams, generate_house
from polo.sim.truth import floor_mask, house_grid, navigability
from polo.sim.world import CompiledHouse, compile_house
from polo.types import EpisodeTruth, GridSpec2D, House


@dataclass
class HouseState:
    """A compiled house, its grid, floor and navigability, and the episode data derived from it."""

    compiled: CompiledHouse
    grid: GridSpec2D
    floor: np.ndarray
    navigable: np.ndarray
    truths: dict[tuple[str, str], EpisodeTruth | None] = field(default_factory=dict)
    start_ok: np.ndarray | None = None  # cells an episode may start from (EpisodeDataset)


class HouseStore:
    """Houses generated with ``params``; navigability is for a disc of ``robot_radius`` on cells
    of ``nav_resolution`` m. The ``cache_size`` most recently loaded are kept, never evicting
    :attr:`pinned` (the simulator's live house)."""

    def __init__(
        self, params: HouseParams, *, robot_radius: float, nav_resolution: float, cache_size: int
    ):
        check_range("sim.nav_resolution", nav_resolution, 0.01, 0.5)
        check_range("sim.house_cache_size", cache_size, 1)
        self.params = params
        self.robot_radius = float(robot_radius)
        self.nav_resolution = float(nav_resolution)
        self.cache_size = int(cache_size)
        self.pinned: HouseState | None = None
        self._cache: OrderedDict[int, HouseState] = OrderedDict()
        self._custom: dict[int, House] = {}

    def load(self, house_seed: int) -> HouseState:
        """Generate + compile (cached) the house ``house_seed`` with its navigability grid."""
        st = self._cache.get(house_seed)
        if st is not None:
            self._cache.move_to_end(house_seed)
            return st
        house = self._custom.get(house_seed) or generate_house(house_seed, self.params)
        compiled = compile_house(house)
        grid = house_grid(house, self.nav_resolution)
        floor = floor_mask(house, grid)
        nav = navigability(house.obstacles, grid, self.robot_radius, floor)
        st = HouseState(compiled, grid, floor, nav)
        self._cache[house_seed] = st
        while len(self._cache) > self.cache_size:
            old_seed, old = self._cache.popitem(last=False)
            if self.pinned is old:
                self._cache[old_seed] = old
                self._cache.move_to_end(old_seed, last=False)
                break
        return st

    def register(self, house: House) -> None:
        """Use a hand-made (or edited) house for ``house.seed`` instead of a generated one."""
        self._custom[house.seed] = house
        self._cache.pop(house.seed, None)
