"""Detector models: per-pixel goal / receptacle scores from instance ids.

* ``detector=gt`` — :class:`GroundTruthDetector`, perfect perception (the paper's upper bound).
* ``detector=detic_like`` — :class:`DeticLikeDetector`, a noise model of an open-vocabulary
  detector (DETIC in the paper): misses that depend on an object's area at the *real* camera's
  resolution and on distance, noisy scores falling with distance, class confusion, false
  positive blobs and ragged mask boundaries. Seeded per episode and step.

Both implement ``types.Detector``. All per-frame work is vectorised per instance (bincount over
the id image) and per pixel (lookup tables, ``scipy.ndimage`` morphology).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy import ndimage
from scipy.special import ndtr

from polo.errors import ConfigError, check_range
from polo.geometry import pixel_rays_camera
from polo.types import CameraSpec, Detection, Observation


def _id_lut(instance_categories: Mapping[int, str], value_of) -> np.ndarray:
    """Array indexed by ``instance_id + 1`` (slot 0 = no hit, last slot = unknown ids)."""
    max_id = max((int(i) for i in instance_categories), default=-1)
    lut = np.zeros(max_id + 3, np.float64)
    for iid, cat in instance_categories.items():
        if int(iid) >= 0:
            lut[int(iid) + 1] = value_of(cat)
    return lut


def _lut_index(ids: np.ndarray, lut_size: int) -> np.ndarray:
    idx = ids.astype(np.int64) + 1
    idx[(idx < 0) | (idx >= lut_size - 1)] = lut_size - 1  # unknown ids -> the empty last slot
    return idx


class GroundTruthDetector:
    """Perfect perception: ``s_goal = 1`` on pixels of goal-category instances, ``s_recp = 1``
    on receptacle-category pixels, 0 elsewhere."""

    def __init__(self) -> None:
        self._goal_lut = np.zeros(2)
        self._recp_lut = np.zeros(2)

    def reset(
        self,
        *,
        goal_category: str,
        receptacle_category: str,
        instance_categories: dict[int, str],
        camera: CameraSpec,
        seed: int = 0,
    ) -> None:
        self._goal_lut = _id_lut(instance_categories, lambda c: float(c == goal_category))
        self._recp_lut = _id_lut(instance_categories, lambda c: float(c == receptacle_category))

    def __call__(self, obs: Observation) -> Detection:
        idx = _lut_index(np.asarray(obs.instance_ids), self._goal_lut.shape[0])
        return Detection(
            s_goal=self._goal_lut[idx].astype(np.float32),
            s_recp=self._recp_lut[idx].astype(np.float32),
        )


class DeticLikeDetector:
    """Noise model of an open-vocabulary detector.

    Per visible instance with ``n`` simulated pixels at mean distance ``d`` (m), the area at the
    real camera's resolution is ``A = camera.ref_scale**2 * n`` and the detection probability::

        P(detect) = max_detect_prob * sigmoid(area_slope * ln(A / area50) - distance_slope * d)

    Misses are persistent per instance (a Gaussian copula with correlation
    ``detection_correlation`` between frames), as a real detector tends to miss the same object
    from similar views. A detected instance gets one label: its own category, or with the
    probabilities of ``confusion[category]`` a similar one (so a vase may fire as the goal
    "cup"). Its score is ``clip(score_close - score_slope * d + N(0, score_noise), score_min,
    1)`` (times ``confusion_score_scale`` when confused) on every pixel of its mask; pixels in a
    one-pixel band around each mask flip in or out with probability ``boundary_noise``.
    ``false_positive_rate`` (goal) and ``recp_false_positive_rate`` (receptacle) are expected
    false-positive blobs per frame: discs of ``fp_radius`` real-camera pixels on the surface of a
    random non-detected pixel, with score ``fp_score +- fp_score_noise``.

    Randomness: a generator seeded by (seed, obs.step, frame counter) per frame and by seed per
    episode for the per-instance latents, so an episode is reproducible.
    """

    def __init__(
        self,
        *,
        area50: float,
        area_slope: float,
        distance_slope: float,
        max_detect_prob: float,
        min_pixels: int,
        detection_correlation: float,
        score_close: float,
        score_slope: float,
        score_noise: float,
        score_min: float,
        confusion: Mapping[str, Mapping[str, float]],
        confusion_correlation: float,
        confusion_score_scale: float,
        false_positive_rate: float,
        recp_false_positive_rate: float,
        fp_radius: float,
        fp_score: float,
        fp_score_noise: float,
        boundary_noise: float,
    ):
        k = "detector."
        check_range(k + "area50", area50, 0, lo_open=True)
        check_range(k + "area_slope", area_slope, 0, lo_open=True)
        check_range(k + "distance_slope", distance_slope, 0)
        check_range(k + "max_detect_prob", max_detect_prob, 0, 1)
        check_range(k + "min_pixels", min_pixels, 1)
        check_range(k + "detection_correlation", detection_correlation, 0, 1, hi_open=True)
        check_range(k + "score_close", score_close, 0, 1)
        check_range(k + "score_slope", score_slope, 0)
        check_range(k + "score_noise", score_noise, 0)
        check_range(k + "score_min", score_min, 0, 1)
        check_range(k + "confusion_correlation", confusion_correlation, 0, 1, hi_open=True)
        check_range(k + "confusion_score_scale", confusion_score_scale, 0, 1)
        check_range(k + "false_positive_rate", false_positive_rate, 0)
        check_range(k + "recp_false_positive_rate", recp_false_positive_rate, 0)
        check_range(k + "fp_radius", fp_radius, 0, lo_open=True)
        check_range(k + "fp_score", fp_score, 0, 1)
        check_range(k + "fp_score_noise", fp_score_noise, 0)
        check_range(k + "boundary_noise", boundary_noise, 0, 1)
        conf = confusion or {}
        self.confusion: dict[str, dict[str, float]] = {}
        for cat, row in conf.items():
            row = dict(row or {})
            for other, p in row.items():
                check_range(f"{k}confusion.{cat}.{other}", p, 0, 1)
            if sum(row.values()) > 1.0 + 1e-9:
                raise ConfigError(f"{k}confusion.{cat}", "confusion probabilities sum above 1")
            self.confusion[str(cat)] = {str(o): float(p) for o, p in row.items()}
        self.area50 = float(area50)
        self.area_slope = float(area_slope)
        self.distance_slope = float(distance_slope)
        self.max_detect_prob = float(max_detect_prob)
        self.min_pixels = int(min_pixels)
        self.detection_correlation = float(detection_correlation)
        self.score_close = float(score_close)
        self.score_slope = float(score_slope)
        self.score_noise = float(score_noise)
        self.score_min = float(score_min)
        self.confusion_correlation = float(confusion_correlation)
        self.confusion_score_scale = float(confusion_score_scale)
        self.false_positive_rate = float(false_positive_rate)
        self.recp_false_positive_rate = float(recp_false_positive_rate)
        self.fp_radius = float(fp_radius)
        self.fp_score = float(fp_score)
        self.fp_score_noise = float(fp_score_noise)
        self.boundary_noise = float(boundary_noise)
        self._camera: CameraSpec | None = None

    # ------------------------------------------------------------------ model pieces
    def label_probabilities(self, category: str, goal: str, recp: str) -> tuple[float, float]:
        """(P(label = goal), P(label = receptacle)) for a detected instance of ``category``."""
        row = self.confusion.get(category, {})
        own = 1.0 - sum(row.values())

        def p_label(target: str) -> float:
            return own if category == target else row.get(target, 0.0)

        pg = p_label(goal)
        pr = 0.0 if recp == goal else p_label(recp)
        return pg, pr

    def detection_probability(self, area_ref, distance) -> np.ndarray:
        """P(detect) of an instance from its real-camera pixel area and distance (m)."""
        a = np.maximum(np.asarray(area_ref, np.float64), 1e-9)
        x = self.area_slope * np.log(a / self.area50) - self.distance_slope * np.asarray(distance)
        return self.max_detect_prob / (1.0 + np.exp(-x))

    # ------------------------------------------------------------------ protocol
    def reset(
        self,
        *,
        goal_category: str,
        receptacle_category: str,
        instance_categories: dict[int, str],
        camera: CameraSpec,
        seed: int = 0,
    ) -> None:
        self._camera = camera
        self._seed = int(seed) & 0xFFFFFFFF
        self._calls = 0
        probs = {
            c: self.label_probabilities(c, goal_category, receptacle_category)
            for c in set(instance_categories.values())
        }
        self._pg = _id_lut(instance_categories, lambda c: probs[c][0])
        self._pr = _id_lut(instance_categories, lambda c: probs[c][1])
        self._own_goal = _id_lut(instance_categories, lambda c: float(c == goal_category))
        self._own_recp = _id_lut(instance_categories, lambda c: float(c == receptacle_category))
        rng = np.random.default_rng([self._seed, 0x5EED])
        n = self._pg.shape[0]
        self._z_det = rng.standard_normal(n)  # per-instance latent detectability
        self._z_lab = rng.standard_normal(n)  # per-instance latent label
        self._ray_norm = np.linalg.norm(pixel_rays_camera(camera), axis=-1)
        r = self.fp_radius / camera.ref_scale
        ri = int(math.ceil(r))
        yy, xx = np.mgrid[-ri : ri + 1, -ri : ri + 1]
        self._disc = (yy**2 + xx**2) <= max(r, 0.5) ** 2

    def __call__(self, obs: Observation) -> Detection:
        if self._camera is None:
            raise RuntimeError("DeticLikeDetector.reset() must be called before use")
        cam = self._camera
        ids = np.asarray(obs.instance_ids)
        depth = np.asarray(obs.depth, np.float64)
        shape = ids.shape
        rng = np.random.default_rng([self._seed, int(obs.step) & 0xFFFFFFFF, self._calls])
        self._calls += 1
        n_lut = self._pg.shape[0]
        idx = _lut_index(ids, n_lut)
        flat = idx.reshape(-1)
        counts = np.bincount(flat, minlength=n_lut)
        rng_m = np.where(np.isfinite(depth), depth * self._ray_norm, 0.0).reshape(-1)
        dist_sum = np.bincount(flat, weights=rng_m, minlength=n_lut)
        counts[0] = 0
        counts[-1] = 0
        cand = np.nonzero((counts >= self.min_pixels) & ((self._pg > 0) | (self._pr > 0)))[0]
        score_goal = np.zeros(n_lut)
        score_recp = np.zeros(n_lut)
        if cand.size:
            dist = dist_sum[cand] / counts[cand]
            area = counts[cand] * cam.ref_scale**2
            p_det = self.detection_probability(area, dist)
            rho = self.detection_correlation
            z = rho * self._z_det[cand] + math.sqrt(1 - rho * rho) * rng.standard_normal(cand.size)
            detected = ndtr(z) < p_det
            rho = self.confusion_correlation
            zl = rho * self._z_lab[cand] + math.sqrt(1 - rho * rho) * rng.standard_normal(cand.size)
            u = ndtr(zl)
            pg, pr = self._pg[cand], self._pr[cand]
            as_goal = detected & (u < pg)
            as_recp = detected & ~as_goal & (u < pg + pr)
            s = self.score_close - self.score_slope * dist
            s = s + self.score_noise * rng.standard_normal(cand.size)
            s = np.clip(s, self.score_min, 1.0)
            scale = self.confusion_score_scale
            sg = s * np.where(self._own_goal[cand] > 0, 1.0, scale)
            sr = s * np.where(self._own_recp[cand] > 0, 1.0, scale)
            score_goal[cand[as_goal]] = sg[as_goal]
            score_recp[cand[as_recp]] = sr[as_recp]
        s_goal = score_goal[idx]
        s_recp = score_recp[idx]
        if self.boundary_noise > 0:
            s_goal = self._ragged(s_goal, rng)
            s_recp = self._ragged(s_recp, rng)
        valid = ids >= 0
        for img, rate in (
            (s_goal, self.false_positive_rate),
            (s_recp, self.recp_false_positive_rate),
        ):
            n_fp = rng.poisson(rate) if rate > 0 else 0
            for _ in range(int(n_fp)):  # a handful of blobs at most, not a pixel loop
                self._blob(img, ids, valid & (img == 0), rng)
        return Detection(
            s_goal=s_goal.reshape(shape).astype(np.float32),
            s_recp=s_recp.reshape(shape).astype(np.float32),
        )

    # ------------------------------------------------------------------ noise pieces
    def _ragged(self, s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Flip pixels in the one-pixel band around detected masks (erode/dilate noise)."""
        mask = s > 0
        if not mask.any():
            return s
        band = ndimage.binary_dilation(mask) & ~ndimage.binary_erosion(mask)
        flip = band & (rng.random(s.shape) < self.boundary_noise)
        grown = ndimage.grey_dilation(s, size=(3, 3))
        out = s.copy()
        out[flip & mask] = 0.0
        add = flip & ~mask
        out[add] = grown[add]
        return out

    def _blob(self, img: np.ndarray, ids: np.ndarray, allowed: np.ndarray, rng) -> None:
        ys, xs = np.nonzero(allowed)
        if ys.size == 0:
            return
        k = int(rng.integers(ys.size))
        cy, cx = int(ys[k]), int(xs[k])
        r = self._disc.shape[0] // 2
        y0, y1 = max(cy - r, 0), min(cy + r + 1, img.shape[0])
        x0, x1 = max(cx - r, 0), min(cx + r + 1, img.shape[1])
        disc = self._disc[y0 - cy + r : y1 - cy + r, x0 - cx + r : x1 - cx + r]
        region = disc & (ids[y0:y1, x0:x1] == ids[cy, cx]) & allowed[y0:y1, x0:x1]
        score = float(np.clip(self.fp_score + self.fp_score_noise * rng.standard_normal(), 0.05, 1))
        img[y0:y1, x0:x1][region] = score
