"""The global voxel grid's placement (:class:`Grid3DSpec`) and the memory a voxel map needs."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from polo.types import GridSpec2D


@dataclass(frozen=True)
class Grid3DSpec:
    """Placement of the global voxel grid: voxel ``[iz, iy, ix]`` spans
    ``origin + (i, i + 1) * voxel_size`` per axis."""

    origin_x: float
    origin_y: float
    origin_z: float
    voxel_size: float
    nz: int
    ny: int
    nx: int

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.nz, self.ny, self.nx)

    def grid2d(self) -> GridSpec2D:
        return GridSpec2D(self.origin_x, self.origin_y, self.voxel_size, self.ny, self.nx)

    def voxel_centres(self, iz, iy, ix) -> np.ndarray:
        vs = self.voxel_size
        return np.stack(
            [
                self.origin_x + (np.asarray(ix) + 0.5) * vs,
                self.origin_y + (np.asarray(iy) + 0.5) * vs,
                self.origin_z + (np.asarray(iz) + 0.5) * vs,
            ],
            axis=-1,
        )


# bytes of the per-voxel arrays (log-odds f4, probability delta f4, stamp u1) and per-column ones
BYTES_PER_VOXEL = 9
BYTES_PER_COLUMN = 14


def physical_memory() -> int:
    """This machine's RAM in bytes (0 when unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0

