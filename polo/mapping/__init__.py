"""3D occupancy and object-probability maps."""

from polo.mapping.likelihood import DistanceWeightedLikelihood
from polo.mapping.voxel_map import Grid3DSpec, Voxel3DMapper

__all__ = ["DistanceWeightedLikelihood", "Grid3DSpec", "Voxel3DMapper"]
