"""Map-based agents: every scorer agent of the paper (POLo, POLo-R, POLo-2D, POLoNet, Max
Coverage, Max Object Probability) and frontier-based exploration (FBE).

They differ in how they pick the next exploration goal (:meth:`ScorerAgent.select_goal`: the
argmax of the scorer over reachable candidate cells, lazily re-scored between full scorings with
``lazy_rescore``; :meth:`FrontierAgent.select_goal`: the nearest frontier cluster). The behaviour
they share (explore, look around, approach a found goal and STOP) is
:class:`polo.agents.map_base.MapAgent`'s.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from polo.agents.map_base import MapAgent
from polo.agents.watchdog import APPROACH_BLOCKS
from polo.errors import ConfigError, check_range
from polo.planning.follower import sample_field
from polo.scoring.polo import combine_sums
from polo.types import CameraSpec, Pose, Scorer, Task

__all__ = ["APPROACH_BLOCKS", "FrontierAgent", "MapAgent", "ScorerAgent"]


class ScorerAgent(MapAgent):
    """Goal = argmax over reachable candidate cells of a scorer (POLo, POLo-R, POLo-2D, POLoNet,
    Max Coverage, Max Object Probability). Candidates are explored, traversable cells of the
    10 cm scoring grid around the agent; POLo-R style scorers (``scorer.select_candidates``) sample
    that many uniformly."""

    @property
    def uses_beta(self) -> bool:
        """Whether beta changes the goal: the scorer's (its second sum can be non-zero)."""
        return bool(self.scorer.uses_beta)

    def __init__(self, *, scorer, beta: float, grid_size: int, min_goal_distance: float,
                 switch_margin: float, lazy_rescore: int, spent_gain: float | None,
                 spent_radius: float, **kwargs):
        super().__init__(**kwargs)
        if spent_gain is not None:
            check_range("agent.spent_gain", spent_gain, 0, lo_open=True)
        check_range("agent.spent_radius", spent_radius, 0)
        # a goal reached whose visit (the walk there and the look around) added less explored
        # area than this (m^2) is spent: candidates within spent_radius of it are not goals from
        # then on. None: off (goals the score keeps predicting gain at are chosen again and again)
        self.spent_gain = None if spent_gain is None else float(spent_gain)
        self.spent_radius = float(spent_radius)
        check_range("agent.beta", beta, 0)
        check_range("agent.grid_size", grid_size, 8)
        check_range("agent.switch_margin", switch_margin, 0)
        check_range("agent.lazy_rescore", lazy_rescore, 0)
        if not isinstance(scorer, Scorer):
            raise ConfigError("agent.scorer", f"{type(scorer).__name__} is not a scorer (it needs "
                              "select_candidates(mask, rng) and sums(grid, candidates))")
        self.scorer = scorer
        self.beta = beta
        self.grid_size = grid_size
        self.min_goal_distance = min_goal_distance
        # hysteresis: the current goal (always re-scored) is kept unless a new candidate beats it
        # by this fraction; without it sampled candidates (POLo-R) make goals flip back and forth
        self.switch_margin = switch_margin
        # lazy greedy between full scorings: a goal reached (or abandoned) less than
        # replan_every steps after the last full scoring re-scores only this many of its best
        # candidates -- their stale sums re-weighted by the current path costs -- on the current
        # map (0 = every selection is a full scoring)
        self.lazy_rescore = int(lazy_rescore)

    def reset(self, task: Task, camera: CameraSpec) -> None:
        super().reset(task, camera)
        self._scored = None  # last full scoring: (t, world x, world y, explore, exploit)
        self._spent: list[np.ndarray] = []
        self._visit: tuple[np.ndarray, float] | None = None  # (last goal, explored m^2 then)

    @staticmethod
    def _explored_m2(maps) -> float:
        explored, g = maps.explored_2d()
        return float(np.count_nonzero(explored)) * g.resolution ** 2

    def _spend(self, maps, pose: Pose) -> float:
        """``spent_gain``: the last goal, if the robot reached it and its visit added less
        explored area than ``spent_gain``, joins the spent goals; the explored area now (m^2)."""
        area = self._explored_m2(maps)
        if self._visit is not None:
            goal, before = self._visit
            reached = math.hypot(goal[0] - pose.x, goal[1] - pose.y) <= max(self.goal_reached,
                                                                              0.5)
            if reached and area - before < self.spent_gain:
                self._spent.append(goal)
        self._visit = None
        return area

    def _combine(self, explore, exploit, path_cost):
        """eq. 3 with this agent's beta and lambda (every scorer's ``score``; the one-sum
        baselines return zeros as the second sum)."""
        return combine_sums(explore, exploit, path_cost, self.beta, self.lambda_)

    def _lazy_goal(self, grid, ok, cost):
        """The goal from the still-valid candidates of the last full scoring, re-scored on the
        current map ``lazy_rescore`` at a time, best stale score first; None (a full scoring
        follows) when none is valid or the test below fails within its budget."""
        _, wx, wy, e_old, x_old = self._scored
        g = grid.grid
        cy, cx = g.world_to_cell(wx, wy)
        inside = g.contains(cy, cx)
        valid = np.zeros(len(wx), bool)
        valid[inside] = ok[cy[inside], cx[inside]]
        idx = np.nonzero(valid)[0]
        if len(idx) == 0:
            return None
        cells = np.stack([cy[idx], cx[idx]], axis=1)
        cost_c = cost[cells[:, 0], cells[:, 1]]
        stale = self._combine(e_old[idx], x_old[idx], cost_c)
        order = np.argsort(-stale, kind="stable")
        # lazy greedy: exploring mostly lowers the sums, so a stale score bounds the fresh one;
        # re-score the best stale candidates in batches until the best fresh score beats every
        # stale score left, within a budget of a quarter of them (else a full scoring follows)
        budget = max(self.lazy_rescore, len(order) // 4)
        best_score, best_cell, done = -np.inf, None, 0
        best_sums = (math.nan, math.nan)
        while done < min(budget, len(order)):
            top = order[done: done + self.lazy_rescore]
            done += len(top)
            e, x = self.scorer.sums(grid, cells[top])
            e_old[idx[top]], x_old[idx[top]] = e, x  # fresher sums for the next lazy pick
            scores = self._combine(e, x, cost_c[top])
            if np.isfinite(scores).any() and np.nanmax(scores) > best_score:
                k = int(np.nanargmax(scores))
                best_score, best_cell = float(scores[k]), cells[top[k]]
                best_sums = (float(e[k]), float(x[k]))
            if done >= len(order) or best_score >= stale[order[done]]:
                break
        else:
            return None
        if best_cell is None or best_score <= 0:
            return None
        self._selection = {"kind": "lazy", "explore": best_sums[0], "exploit": best_sums[1],
                           "score": best_score, "candidates": int(done)}
        bx, by = g.cell_to_world(best_cell[0], best_cell[1])
        return float(bx), float(by)

    def select_goal(self, maps, pose, pmap, from_robot):
        if self.spent_gain is None:
            return self._select_goal(maps, pose, pmap, from_robot)
        area = self._spend(maps, pose)
        goal = self._select_goal(maps, pose, pmap, from_robot)
        if goal is not None:
            self._visit = (np.asarray(goal, dtype=float), area)
        return goal

    def _select_goal(self, maps, pose, pmap, from_robot):
        grid = maps.scoring_grid(pose.x, pose.y, self.grid_size)
        g = grid.grid
        explored, egrid = maps.explored_2d()
        # candidate cells: centres explored, traversable and reachable on the planning map
        iy, ix = np.mgrid[: g.ny, : g.nx]
        cx, cy = g.cell_to_world(iy, ix)
        cost = sample_field(from_robot, pmap.grid, cx, cy)
        ey, ex = egrid.world_to_cell(cx, cy)
        inside = egrid.contains(ey, ex)
        seen = np.zeros_like(inside)
        seen[inside] = explored[ey[inside], ex[inside]]
        ok = np.isfinite(cost) & seen & (np.hypot(cx - pose.x, cy - pose.y)
                                         >= self.min_goal_distance) & ~self._near_bad_goal(cx, cy)
        if self._spent:
            ok &= ~self._near(self._spent, cx, cy, self.spent_radius)
        if (self.lazy_rescore and self._scored is not None
                and self._t - self._scored[0] < self.replan_every):
            goal = self._lazy_goal(grid, ok, cost)
            if goal is not None:
                return goal
        # the scorer decides which cells it scores (all, or a POLo-R style random subset)
        cand = self.scorer.select_candidates(ok, self._rng)
        if len(cand) == 0:
            return None
        current = -1
        if self._goal is not None:  # re-score the current goal if it is still a valid candidate
            gy, gx = g.world_to_cell(self._goal[0], self._goal[1])
            if g.contains(gy, gx) and ok[int(gy), int(gx)]:
                hit = np.nonzero((cand[:, 0] == gy) & (cand[:, 1] == gx))[0]
                if len(hit):
                    current = int(hit[0])
                else:
                    cand = np.vstack([cand, [[int(gy), int(gx)]]])
                    current = len(cand) - 1
        path_cost = cost[cand[:, 0], cand[:, 1]]
        explore, exploit = self.scorer.sums(grid, cand)
        scores = self._combine(explore, exploit, path_cost)
        wx, wy = g.cell_to_world(cand[:, 0], cand[:, 1])
        self._scored = (self._t, np.asarray(wx, float), np.asarray(wy, float),
                        np.array(explore, np.float64), np.array(exploit, np.float64))
        heat = np.full(g.shape, np.nan, dtype=np.float32)
        heat[cand[:, 0], cand[:, 1]] = scores
        self._info_extra = {"score_map": heat, "score_grid": g}
        kind = "full"
        if not np.isfinite(scores).any() or np.nanmax(scores) <= 0:
            # nothing left to gain: head for the farthest reachable explored cell
            best = int(np.argmax(path_cost))
            kind = "fallback"
        else:
            best = int(np.nanargmax(scores))
            if current >= 0 and best != current and np.isfinite(scores[current]) and \
                    scores[best] < (1.0 + self.switch_margin) * scores[current]:
                best = current
        self._selection = {"kind": kind, "explore": float(explore[best]),
                           "exploit": float(exploit[best]), "score": float(scores[best]),
                           "candidates": int(len(cand)), "kept": bool(best == current)}
        bx, by = g.cell_to_world(cand[best, 0], cand[best, 1])
        return float(bx), float(by)


class FrontierAgent(MapAgent):
    """Frontier-based exploration: nearest (geodesic) frontier cluster of at least
    ``min_frontier_cells`` cells; then the shared approach-on-detection behaviour."""

    def __init__(self, *, min_frontier_cells: int, min_frontier_distance: float, **kwargs):
        super().__init__(**kwargs)
        check_range("agent.min_frontier_cells", min_frontier_cells, 1)
        check_range("agent.min_frontier_distance", min_frontier_distance, 0)
        self.min_frontier_cells = min_frontier_cells
        # the camera (1.31 m, tilted 30 deg down) never sees the floor within ~0.9 m of the
        # robot: frontiers there are seen only after leaving, so they are not goals
        self.min_frontier_distance = min_frontier_distance

    def select_goal(self, maps, pose, pmap, from_robot):
        front, fgrid = maps.frontiers_2d()
        fy, fx = np.nonzero(front)
        if len(fy) == 0:
            return None
        # pool frontier cells onto the planning grid, cluster them (8-connected)
        wx, wy = fgrid.cell_to_world(fy, fx)
        py, px = pmap.grid.world_to_cell(wx, wy)
        ok = pmap.grid.contains(py, px) & (
            np.hypot(wx - pose.x, wy - pose.y) >= self.min_frontier_distance
        ) & ~self._near_bad_goal(wx, wy)
        mask = np.zeros(pmap.grid.shape, dtype=bool)
        mask[py[ok], px[ok]] = True
        labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
        if n == 0:
            return None
        sizes = ndimage.sum_labels(mask, labels, index=np.arange(1, n + 1))
        # frontier cells sit next to unknown space: reach them through their free neighbourhood
        reach = ndimage.grey_erosion(np.where(np.isfinite(from_robot), from_robot, np.inf),
                                     size=(5, 5))
        cost = np.where(mask, reach, np.inf)
        best_cost = ndimage.minimum(cost, labels, index=np.arange(1, n + 1))
        best_cost = np.where(sizes >= self.min_frontier_cells, best_cost, np.inf)
        best_cost = np.where(best_cost < self.goal_reached, np.inf, best_cost)
        if not np.isfinite(best_cost).any():
            return None
        lab = int(np.argmin(best_cost)) + 1
        cells = np.argwhere((labels == lab) & np.isfinite(cost))
        c = cells[np.argmin(cost[cells[:, 0], cells[:, 1]])]
        gx, gy = pmap.grid.cell_to_world(c[0], c[1])
        return float(gx), float(gy)
