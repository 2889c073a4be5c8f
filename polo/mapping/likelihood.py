"""Local likelihood ``p(v | o_t) = g(s_goal, s_recp, d)`` of the object-probability map
(it enters the paper's equation (2)). Config node ``mapper.likelihood``.

A likelihood is any callable ``(s_goal, s_recp, distance, p0) -> p`` over equal-shaped float
arrays (one entry per voxel observed in a frame), returning probabilities in (0, 1). ``p == p0``
means "no information" (the voxel's log-odds does not move).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from polo.errors import ConfigError, check_range


def logit(p):
    p = np.asarray(p, dtype=np.float64)
    return np.log(p) - np.log1p(-p)


def sigmoid(x):
    return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64)))


class Likelihood(Protocol):
    def __call__(
        self, s_goal: np.ndarray, s_recp: np.ndarray, distance: np.ndarray, p0: float
    ) -> np.ndarray: ...


class DistanceWeightedLikelihood:
    """Distance-weighted combination of goal and receptacle evidence, combined in log-odds.

    With ``L(p) = logit(p) - logit(p0)``, ``w_c(d)`` = 1 within ``close_distance``, falling
    linearly to 0 at ``far_distance`` and ``w_f = 1 - w_c``::

        logit p(v|o) - logit p0 =
            s_goal * exp(-d / goal_decay) * L(p_goal)                       # goal seen
          + (1 - s_goal) * [ s_recp * (w_f L(p_recp_far) + w_c L(p_recp_checked))
                           + (1 - s_recp) * (w_f L(p_background_far)
                                             + w_c L(p_background_close)) ]

    so goal pixels raise p with a confidence that decays with distance, receptacle surfaces seen
    from far raise p (an object may rest there unseen), and any surface seen from close without
    a goal detection lowers p (it was checked). ``p_background_far=None`` means p0 (no change).
    """

    def __init__(
        self,
        *,
        p_goal: float,
        goal_decay: float,
        p_recp_far: float,
        p_recp_checked: float,
        p_background_close: float,
        p_background_far: float | None,
        close_distance: float,
        far_distance: float,
    ):
        k = "mapper.likelihood."
        for name, v in (
            ("p_goal", p_goal),
            ("p_recp_far", p_recp_far),
            ("p_recp_checked", p_recp_checked),
            ("p_background_close", p_background_close),
        ):
            check_range(k + name, v, 0, 1, lo_open=True, hi_open=True)
        if p_background_far is not None:
            check_range(k + "p_background_far", p_background_far, 0, 1, lo_open=True, hi_open=True)
        check_range(k + "goal_decay", goal_decay, 0, lo_open=True)
        check_range(k + "close_distance", close_distance, 0)
        check_range(k + "far_distance", far_distance, 0)
        if far_distance <= close_distance:
            raise ConfigError(k + "far_distance", f"{far_distance} must exceed close_distance")
        self.p_goal = float(p_goal)
        self.goal_decay = float(goal_decay)
        self.p_recp_far = float(p_recp_far)
        self.p_recp_checked = float(p_recp_checked)
        self.p_background_close = float(p_background_close)
        self.p_background_far = None if p_background_far is None else float(p_background_far)
        self.close_distance = float(close_distance)
        self.far_distance = float(far_distance)

    def check_prior(self, p0: float) -> None:
        """The mapper's prior must sit above the "checked" likelihoods (a close look lowers p)."""
        for name in ("p_recp_checked", "p_background_close"):
            v = getattr(self, name)
            if v >= p0:
                raise ConfigError(
                    f"mapper.likelihood.{name}",
                    f"{v} must be below mapper.p0={p0} (a surface checked from close lowers p)",
                )

    def log_ratio(
        self, s_goal: np.ndarray, s_recp: np.ndarray, distance: np.ndarray, p0: float
    ) -> np.ndarray:
        """``logit p(v|o) - logit p0`` (the increment of eq. 2), float64."""
        l0 = float(logit(p0))
        sg = np.clip(np.asarray(s_goal, np.float64), 0.0, 1.0)
        sr = np.clip(np.asarray(s_recp, np.float64), 0.0, 1.0)
        d = np.asarray(distance, np.float64)
        w_c = np.clip((self.far_distance - d) / (self.far_distance - self.close_distance), 0.0, 1.0)
        w_f = 1.0 - w_c
        bg_far = 0.0 if self.p_background_far is None else float(logit(self.p_background_far)) - l0
        recp = w_f * (float(logit(self.p_recp_far)) - l0) + w_c * (
            float(logit(self.p_recp_checked)) - l0
        )
        bg = w_f * bg_far + w_c * (float(logit(self.p_background_close)) - l0)
        goal = np.exp(-d / self.goal_decay) * (float(logit(self.p_goal)) - l0)
        return sg * goal + (1.0 - sg) * (sr * recp + (1.0 - sr) * bg)

    def __call__(
        self, s_goal: np.ndarray, s_recp: np.ndarray, distance: np.ndarray, p0: float
    ) -> np.ndarray:
        return sigmoid(float(logit(p0)) + self.log_ratio(s_goal, s_recp, distance, p0))
