"""What a rerun recording shows of the world and the maps: the house (rooms, walls, furniture,
objects, goal instances, success region, promising surfaces), the mapper's occupied voxels and
the agent's score map."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from polo.types import EpisodeSpec, EpisodeTruth, House, Kind
from polo.viz import paths
from polo.viz.rerun_style import (
    CLUTTER_COLOR,
    GOAL_COLOR,
    PROMISING_COLOR,
    SUCCESS_COLOR,
    WALL_COLOR,
    category_color,
    packed_colors,
)


class MapLogging:
    """The house and map part of :class:`polo.viz.rerun_recorder.RerunRecorder` (``_log`` and
    the settings are the recorder's)."""

    def _log_house(self, house: House, truth: EpisodeTruth, episode: EpisodeSpec) -> None:
        by_kind: dict[Kind, list] = {k: [] for k in Kind}
        for inst in house.instances.values():
            by_kind[Kind(inst.kind)].append(inst)
        if house.rooms:
            mins = [(r.xmin, r.ymin, -0.02) for r in house.rooms]
            sizes = [(r.xmax - r.xmin, r.ymax - r.ymin, 0.02) for r in house.rooms]
            colors = [category_color(r.room_type, 0.25, 0.95) for r in house.rooms]
            labels = [r.room_type for r in house.rooms]
            self._log(paths.HOUSE_FLOOR, rr.Boxes3D(mins=mins, sizes=sizes, colors=colors,
                                                     labels=labels, fill_mode="solid",
                                                     show_labels=False), static=True)
        elif by_kind[Kind.FLOOR]:
            self._log_instances(paths.HOUSE_FLOOR, by_kind[Kind.FLOOR], (220, 220, 220, 255),
                                labels=False)
        self._log_instances(paths.HOUSE_WALLS, by_kind[Kind.WALL], WALL_COLOR, labels=False)
        self._log_instances(paths.HOUSE_RECEPTACLES, by_kind[Kind.RECEPTACLE], None, labels=True)
        self._log_instances(paths.HOUSE_CLUTTER, by_kind[Kind.CLUTTER], CLUTTER_COLOR,
                            labels=False)
        goal_ids = set(truth.goal_instance_ids) | set(episode.goal_instance_ids)
        objects = [i for i in by_kind[Kind.OBJECT] if i.instance_id not in goal_ids]
        self._log_instances(paths.HOUSE_OBJECTS, objects, None, labels=True, bright=True)
        goals = [house.instances[i] for i in sorted(goal_ids) if i in house.instances]
        if goals:
            mn = np.array([g.aabb_min for g in goals]) - 0.05
            mx = np.array([g.aabb_max for g in goals]) + 0.05
            self._log(paths.HOUSE_GOAL_INSTANCES, rr.Boxes3D(
                mins=mn, sizes=mx - mn, colors=GOAL_COLOR, radii=0.015,
                labels=[f"goal: {g.category}" for g in goals], show_labels=True), static=True)
        if truth.success_region is not None and truth.success_region.any():
            iy, ix = np.nonzero(truth.success_region)
            stride = max(1, len(iy) // 20_000)
            x, y = truth.grid.cell_to_world(iy[::stride], ix[::stride])
            xyz = np.stack([x, y, np.full_like(x, 0.01)], axis=1).astype(np.float32)
            self._log(paths.HOUSE_SUCCESS_REGION, rr.Points3D(
                xyz, colors=(*SUCCESS_COLOR[:3], 110), radii=truth.grid.resolution / 2),
                static=True)
        if truth.promising_surfaces:
            s = truth.promising_surfaces
            self._log(paths.HOUSE_PROMISING, rr.Boxes3D(
                mins=[(p.xmin, p.ymin, p.z) for p in s],
                sizes=[(p.xmax - p.xmin, p.ymax - p.ymin, 0.005) for p in s],
                colors=PROMISING_COLOR, radii=0.01), static=True)

    def _log_instances(self, entity: str, instances: list, color, *, labels: bool,
                       bright: bool = False) -> None:
        if not instances:
            return
        mn = np.array([i.aabb_min for i in instances], dtype=np.float32)
        mx = np.array([i.aabb_max for i in instances], dtype=np.float32)
        if color is None:
            sat, val = (0.9, 1.0) if bright else (0.45, 0.8)
            colors = [category_color(i.category, sat, val) for i in instances]
        else:
            colors = color
        self._log(entity, rr.Boxes3D(
            mins=mn, sizes=mx - mn, colors=colors, fill_mode="solid",
            labels=[i.category for i in instances] if labels else None,
            show_labels=bool(labels and bright)), static=True)

    def _log_voxels(self, maps) -> None:
        xyz, p = maps.occupied_voxels(max_points=self.max_voxels)
        xyz = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
        p = np.asarray(p, dtype=np.float32).reshape(-1)
        if len(xyz) != len(p):
            raise ValueError(f"occupied_voxels returned {len(xyz)} positions, {len(p)} "
                             "probabilities")
        size = float(getattr(maps, "voxel_size", self.voxel_size))
        self._log(paths.MAP_VOXELS, rr.Points3D(xyz, colors=packed_colors(p), radii=size / 2))

    def _log_score_map(self, score: np.ndarray, grid, step: int) -> None:
        score = np.asarray(score, dtype=np.float32)
        if score.shape != grid.shape:
            raise ValueError(f"score_map shape {score.shape} != score_grid shape {grid.shape}")
        last = self._last_score
        if last is not None and last[1] == grid and np.array_equal(last[0], score,
                                                                   equal_nan=True):
            return  # unchanged since it was last logged
        self._last_score, self._last_score_step = (score.copy(), grid), step
        valid = np.isfinite(score)
        iy, ix = np.nonzero(valid)
        if len(iy) == 0:
            self._log(paths.MAP_SCORE, rr.Clear(recursive=False))
            return
        stride = max(1, math.ceil(len(iy) / self.max_score_points))
        iy, ix = iy[::stride], ix[::stride]
        vals = score[iy, ix]
        x, y = grid.cell_to_world(iy, ix)
        xyz = np.stack([x, y, np.full_like(x, 0.02)], axis=1).astype(np.float32)
        lo, hi = float(vals.min()), float(vals.max())
        self._log(paths.MAP_SCORE, rr.Points3D(xyz, colors=packed_colors(vals, lo, hi),
                                               radii=grid.resolution * math.sqrt(stride) / 2))
