"""``mapper=voxel3d``: global 3D occupancy and object-probability voxel maps.

One grid, centred on the start pose and axis-aligned with the world, indexed ``[z, y, x]``:

* occupancy log-odds from depth: free space carved along every pixel ray (3D DDA), the end
  voxel hit; returns beyond range carve free space only; clamped; states by thresholds;
* object probability M^p in log-odds, the paper's equation (2)
  ``l_t(v) = l_{t-1}(v) + logit(p(v|o_t)) - logit(p0)``, clamped, applied only to voxels hit in
  the frame; ``p(v|o_t)`` comes from the ``likelihood`` node. Known-free voxels report p = 0 and
  unobserved voxels the prior p0. The rules beyond eq. (2) (remembered support, far checks, the
  permanent check) are :class:`polo.mapping.evidence_rules.EvidenceRules`; the map's read-only
  views (2D maps, goal argmax) :class:`polo.mapping.map_views.MapViews`.

Storage: ``float32`` occupancy log-odds (0 = prior 0.5) and ``float32`` probability log-odds
*relative to the prior* (0 = p0), so a reset is two lazily zeroed allocations. Derived 2D views
are maintained incrementally by the carving kernel (explored columns, per-column obstacle
counts) or recomputed only for columns the last frames changed.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from polo.errors import ConfigError, check_choice, check_range
from polo.geometry import camera_position, camera_rotation, pixel_rays_camera
from polo.mapping import _kernels as K
from polo.mapping.evidence_rules import EvidenceRules, bump
from polo.mapping.grid3d import BYTES_PER_COLUMN, BYTES_PER_VOXEL, Grid3DSpec, physical_memory
from polo.mapping.likelihood import logit
from polo.mapping.map_views import MapViews
from polo.types import CameraSpec, Detection, Observation, Pose, Task


class Voxel3DMapper(EvidenceRules, MapViews):
    """3D occupancy + object-probability voxel maps; implements ``types.Mapper``/``MapView``.

    Args:
        voxel_size: voxel edge (m).
        extent_x, extent_y: horizontal size of the grid (m), centred on the start pose.
        height: vertical extent from the floor (m); layers ``round(height / voxel_size)``.
        max_range: planar range beyond which returns only carve free space (None = camera's
            max_depth).
        p_hit, p_miss: inverse sensor model of the occupancy map (per-frame update of a voxel
            hit / passed through).
        p_occ_min, p_occ_max: clamping of occupancy probability.
        occupied_threshold, free_threshold: occupied if p > occupied_threshold, free if
            p < free_threshold, else unknown (never observed voxels are exactly 0.5).
        p0: prior object probability of an unobserved voxel (eq. 2).
        p_min, p_max: clamping of the object probability.
        no_goal_cap: evidence without a goal detection (s_goal < goal_evidence) never raises p
            above this in one frame (keeps far receptacle evidence, which eq. 2 would accumulate
            frame after frame, from looking like a found goal); 1.0 disables it (pure eq. 2).
        goal_evidence: goal score from which evidence counts as a goal detection for the cap.
        robot_height: obstacles for navigable_2d are occupied voxels whose layer starts in
            [obstacle_min_height, robot_height).
        obstacle_min_height: lower bound of obstacle layers (m); the floor is below it.
        floor_tolerance: returns this far below z = 0 (m) count as floor in layer 0.
        carve_levels: coarse-to-fine free-space carving. Near the camera neighbouring rays
            cross the same voxels many times over; with L levels a pixel whose (row, col) are
            both multiples of 2^k (k < L) starts carving only where the rays of the coarser
            levels (every 2^(k+1)-th pixel) are still ``carve_spacing`` voxels apart or
            closer; every ray still hits its end voxel and carves its far part. 0 = every ray
            carves from the camera (exact, slower).
        carve_spacing: ray spacing (in voxels) up to which a coarser level alone carves.
        likelihood: the ``p(v|o_t) = g(s_goal, s_recp, d)`` model (mapper.likelihood).
        checked_for_good, checked_rule: the permanent check of a surface (see ``checked_rule``
            below).
        unsupported_goal: what a goal detection (score >= ``goal_evidence``) with no receptacle
            pixel within ``goal_support_px`` says: ``checked``, a surface seen without the goal
            (the "X on Y" rule taken literally); ``ignore``, nothing this frame: the frame
            missed the receptacle, which says nothing of the goal on it.
        detected_miss_scale: factor in (0, 1] on the negative evidence a frame without a goal
            detection gives a voxel that has had one: a detector that finds the goal in a
            fraction q of its close views makes such a miss worth about log(1 - q), far less
            than the likelihood's close miss of a surface (1.0: the likelihood's own weight).
        support_memory: m; 0 = off. A goal pixel with no receptacle pixel near it in this frame
            is still supported ("X on Y") when a voxel an earlier frame detected as receptacle
            lies at most this far below its hit voxel and this far around it: a receptacle's
            label flickers between frames (the detector's persistent confusion), the surface it
            was seen as stays where it is.
        support_memory_share: in [0, 1): a voxel supports from memory only when at least this
            share of the frames that hit it detected it as receptacle (0: any one frame), so a
            single frame's mislabel of another surface supports nothing.
        support_memory_frames: the frames (at least 1) that must have detected a voxel as
            receptacle before it supports from memory.
        far_checks: under ``checked_rule="no_far_raise"``, the raising looks (hits from within
            ``checked_for_good`` without a goal detection that the likelihood's far weight turns
            into a raise, 1.4-2.5 m) after which a voxel that never had a goal detection is
            checked as a lowering look would check it, and drops to at most the prior (None:
            only a lowering look checks; the low levels of a shelf, which from close the level
            above hides, were raised by every look from where they are visible, for good).
    """

    def __init__(
        self,
        *,
        voxel_size: float,
        extent_x: float,
        extent_y: float,
        height: float,
        max_range: float | None,
        p_hit: float,
        p_miss: float,
        p_occ_min: float,
        p_occ_max: float,
        occupied_threshold: float,
        free_threshold: float,
        p0: float,
        p_min: float,
        p_max: float,
        no_goal_cap: float,
        goal_evidence: float,
        robot_height: float,
        obstacle_min_height: float,
        floor_tolerance: float,
        carve_levels: int,
        carve_spacing: float,
        goal_support_px: int,
        likelihood,
        checked_for_good: float | None,
        checked_rule: str,
        unsupported_goal: str,
        detected_miss_scale: float,
        support_memory: float,
        support_memory_share: float,
        support_memory_frames: int,
        far_checks: int | None,
    ):
        k = "mapper."
        check_range(k + "voxel_size", voxel_size, 0.005, 1.0)
        check_range(k + "extent_x", extent_x, voxel_size, 1000.0)
        check_range(k + "extent_y", extent_y, voxel_size, 1000.0)
        check_range(k + "height", height, voxel_size, 10.0)
        if max_range is not None:
            check_range(k + "max_range", max_range, 0, lo_open=True)
        check_range(k + "p_hit", p_hit, 0.5, 1, lo_open=True, hi_open=True)
        check_range(k + "p_miss", p_miss, 0, 0.5, lo_open=True, hi_open=True)
        check_range(k + "p_occ_min", p_occ_min, 0, 0.5, lo_open=True, hi_open=True)
        check_range(k + "p_occ_max", p_occ_max, 0.5, 1, lo_open=True, hi_open=True)
        check_range(k + "occupied_threshold", occupied_threshold, p_occ_min, p_occ_max)
        check_range(k + "free_threshold", free_threshold, p_occ_min, occupied_threshold)
        check_range(k + "p0", p0, 0, 1, lo_open=True, hi_open=True)
        check_range(k + "p_min", p_min, 0, p0, lo_open=True)
        check_range(k + "p_max", p_max, p0, 1, hi_open=True)
        check_range(k + "no_goal_cap", no_goal_cap, p0, 1)
        check_range(k + "goal_evidence", goal_evidence, 0, 1)
        check_range(k + "robot_height", robot_height, 0, lo_open=True)
        check_range(k + "obstacle_min_height", obstacle_min_height, 0, robot_height)
        check_range(k + "floor_tolerance", floor_tolerance, 0, 1)
        check_range(k + "carve_levels", carve_levels, 0, 6)
        if int(carve_levels) != carve_levels:
            raise ConfigError(k + "carve_levels", f"expected an integer, got {carve_levels!r}")
        check_range(k + "carve_spacing", carve_spacing, 0, 2, lo_open=True)
        check_range(k + "goal_support_px", goal_support_px, 0, 64)
        if not callable(likelihood):
            raise ConfigError(k + "likelihood", f"expected a callable, got {type(likelihood)}")
        self.voxel_size = float(voxel_size)
        self.nx = int(round(extent_x / voxel_size))
        self.ny = int(round(extent_y / voxel_size))
        self.nz = int(round(height / voxel_size))
        need = self.nz * self.ny * self.nx * BYTES_PER_VOXEL + self.ny * self.nx * BYTES_PER_COLUMN
        ram = physical_memory()
        if ram and need > ram:
            raise ConfigError(k + "extent_x", f"a {self.nx} x {self.ny} x {self.nz} voxel map "
                              f"needs up to {need / 2**30:.1f} GiB, more than this machine's "
                              f"{ram / 2**30:.1f} GiB; lower {k}extent_x / {k}extent_y / "
                              f"{k}height or raise {k}voxel_size")
        self.max_range = None if max_range is None else float(max_range)
        self.l_hit = float(logit(p_hit))
        self.l_miss = float(logit(p_miss))
        self.l_occ_min = float(logit(p_occ_min))
        self.l_occ_max = float(logit(p_occ_max))
        self.thr_occ = float(logit(occupied_threshold))
        self.thr_free = float(logit(free_threshold))
        self.p0 = float(p0)
        self.l0 = float(logit(p0))
        self.dl_min = float(logit(p_min)) - self.l0
        # a surface seen from within this distance (m) without a goal detection is checked for
        # good: its probability stays at p_min whatever later, farther frames say (None: today's
        # model, where two far frames can raise a checked receptacle top above delta again)
        if checked_for_good is not None:
            check_range(k + "checked_for_good", checked_for_good, 0, lo_open=True)
        self.checked_for_good = None if checked_for_good is None else float(checked_for_good)
        # what being checked does to a voxel: "floor" holds it at p_min whatever later frames say
        # (a goal detection un-checks it); "no_far_raise" only refuses the evidence that would
        # raise it without a goal detection (the far views of a receptacle), while close misses
        # and goal detections count as they do unchecked. Under "no_far_raise" a voxel becomes
        # checked only when a frame within checked_for_good lowered it (the likelihood's close
        # look), so a surface first seen from farther can still become promising.
        # "seen_close": a voxel that never had a goal detection and is hit from within
        # checked_for_good by a frame without one is checked: its p drops to at most the prior
        # (no longer promising) and far views no longer raise it; a goal detection un-checks it
        # for good (from then on it follows the likelihood, as under "no_far_raise"). The
        # authors' permanent check for surfaces that never showed the goal, robust to a noisy
        # detector's misses on the goal itself.
        check_choice(k + "checked_rule", checked_rule, ("floor", "no_far_raise", "seen_close"))
        self.checked_rule = str(checked_rule)
        check_choice(k + "unsupported_goal", unsupported_goal, ("checked", "ignore"))
        self.unsupported_goal = str(unsupported_goal)
        check_range(k + "detected_miss_scale", detected_miss_scale, 0, 1, lo_open=True)
        self.detected_miss_scale = float(detected_miss_scale)
        check_range(k + "support_memory", support_memory, 0, 1)
        self.support_memory = float(support_memory)
        check_range(k + "support_memory_share", support_memory_share, 0, 1, hi_open=True)
        self.support_memory_share = float(support_memory_share)
        check_range(k + "support_memory_frames", support_memory_frames, 1, 255)
        self.support_memory_frames = int(support_memory_frames)
        # checked_rule "no_far_raise": a voxel that never had a goal detection and was hit by this
        # many frames from within checked_for_good that raised it without a goal detection (looks
        # from 1.4-2.5 m, where the likelihood's far weight wins) is checked too: its p drops to
        # at most the prior and far views no longer raise it (None: only a lowering frame checks)
        if far_checks is not None:
            check_range(k + "far_checks", far_checks, 1, 255)
            if checked_for_good is None or checked_rule != "no_far_raise":
                raise ConfigError(k + "far_checks", "needs mapper.checked_for_good set and "
                                  f"mapper.checked_rule=no_far_raise (got {checked_for_good}, "
                                  f"{checked_rule!r})")
        self.far_checks = None if far_checks is None else int(far_checks)
        self.dl_max = float(logit(p_max)) - self.l0
        self.dl_cap = float(logit(min(no_goal_cap, 1 - 1e-12))) - self.l0
        self.goal_evidence = float(goal_evidence)
        self.robot_height = float(robot_height)
        self.obstacle_min_height = float(obstacle_min_height)
        self.floor_tolerance = float(floor_tolerance)
        self.carve_levels = int(carve_levels)
        self.carve_spacing = float(carve_spacing)
        self.goal_support_px = int(goal_support_px)
        check_prior = getattr(likelihood, "check_prior", None)  # optional part of the protocol
        if check_prior is not None:
            check_prior(p0)
        self.likelihood = likelihood
        self._camera: CameraSpec | None = None
        self._spec: Grid3DSpec | None = None

    # ------------------------------------------------------------------ lifecycle
    def reset(self, pose: Pose, camera: CameraSpec, task: Task | None = None) -> None:
        """Start a new, empty map centred on ``pose`` (fresh lazily zeroed arrays)."""
        vs = self.voxel_size
        self._spec = Grid3DSpec(
            origin_x=pose.x - self.nx * vs / 2.0,
            origin_y=pose.y - self.ny * vs / 2.0,
            origin_z=0.0,
            voxel_size=vs,
            nz=self.nz,
            ny=self.ny,
            nx=self.nx,
        )
        shape = (self.nz, self.ny, self.nx)
        # np.zeros maps zero pages on demand: reset costs no full-grid pass
        self.log_odds_occ = np.zeros(shape, np.float32)
        self._dprob = np.zeros(shape, np.float32)
        self._stamp = np.zeros(shape, np.uint8)
        self._frame = 0
        self._explored = np.zeros((self.ny, self.nx), np.bool_)
        self._obst = np.zeros((self.ny, self.nx), np.int16)
        self._dirty = np.zeros((self.ny, self.nx), np.bool_)
        self._colmax = np.full((self.ny, self.nx), -np.inf, np.float32)
        self._colarg = np.full((self.ny, self.nx), -1, np.int16)
        self._checked = np.zeros(self.nz * self.ny * self.nx, np.bool_)  # checked_for_good flags
        # checked_rule "seen_close": voxels that ever had a goal detection (never checked again)
        # (and for detected_miss_scale < 1: the voxels whose misses weigh less)
        self._goal_seen = (np.zeros(self.nz * self.ny * self.nx, np.bool_)
                           if self.checked_rule == "seen_close" or self.detected_miss_scale < 1
                           or self.far_checks is not None else None)
        # far_checks: per voxel, the raising looks from within checked_for_good (saturating count)
        self._far_looks = (np.zeros(self.nz * self.ny * self.nx, np.uint8)
                           if self.far_checks is not None else None)
        # support_memory > 0: per voxel, the frames that detected it as receptacle and the frames
        # that hit it (saturating counts), and the offsets of the neighbourhood (r voxels
        # around, r below) a goal voxel looks for a remembered receptacle in
        n = self.nz * self.ny * self.nx
        self._recp_seen = np.zeros(n, np.uint8) if self.support_memory > 0 else None
        self._hits_seen = np.zeros(n, np.uint8) if self.support_memory > 0 else None
        if self.support_memory > 0:
            r = max(1, int(round(self.support_memory / vs)))
            dz, dy, dx = np.meshgrid(np.arange(-r, 1), np.arange(-r, r + 1), np.arange(-r, r + 1),
                                     indexing="ij")
            self._memory_offsets = np.stack([dz.ravel(), dy.ravel(), dx.ravel()], 1)
        self._bbox = np.array([self.ny, -1, self.nx, -1], np.int64)
        self._camera = camera
        self.task = task
        self._rays_cam = pixel_rays_camera(camera).reshape(-1, 3)
        self._ray_norm = np.linalg.norm(self._rays_cam, axis=1).astype(np.float32)
        n = self._rays_cam.shape[0]
        size = 1 << int(math.ceil(math.log2(max(2 * n, 2))))
        self._hkeys = np.full(size, -1, np.int64)
        self._hidx = np.zeros(size, np.int64)
        self._hit_vox = np.empty(n, np.int64)
        self._t_start = self._carve_start(camera)
        vs = self.voxel_size
        self._obst_lo = int(math.ceil(self.obstacle_min_height / vs - 1e-9))
        self._obst_hi = min(int(math.ceil(self.robot_height / vs - 1e-9)), self.nz)
        self.n_updates = 0
        self.last_steps = 0

    def _carve_start(self, camera: CameraSpec) -> np.ndarray:
        """Planar depth at which each pixel's ray starts carving (see ``carve_levels``)."""
        levels = self.carve_levels
        v, u = np.meshgrid(np.arange(camera.height), np.arange(camera.width), indexing="ij")
        level = np.zeros(v.shape, np.int64)
        for k in range(1, levels + 1):
            level[(v % (1 << k) == 0) & (u % (1 << k) == 0)] = k
        # rays every 2^(k+1) pixels are spacing * voxel apart at planar depth t below
        t = self.carve_spacing * self.voxel_size * camera.fx / (2.0 ** (level + 1))
        t[level >= levels] = 0.0
        return t.reshape(-1).astype(np.float64)

    def _require(self) -> Grid3DSpec:
        if self._spec is None:
            raise RuntimeError("Voxel3DMapper.reset() must be called before use")
        return self._spec

    @property
    def grid3d(self) -> Grid3DSpec:
        return self._require()

    @property
    def log_odds_prob(self) -> np.ndarray:
        """Object-probability log-odds ``l(v)`` of eq. (2) (a full-grid copy; for inspection)."""
        self._require()
        return self._dprob + np.float32(self.l0)

    @property
    def log_odds_prob_relative(self) -> np.ndarray:
        """``l(v) - logit(p0)``, the stored array (a view; 0 = prior)."""
        return self._dprob

    # ------------------------------------------------------------------ update
    def update(self, obs: Observation, detection: Detection | None = None) -> None:
        """Integrate one frame: occupancy from ``obs.depth``, then eq. (2) on the hit voxels."""
        spec = self._require()
        cam = self._camera
        depth = np.ascontiguousarray(obs.depth, dtype=np.float32).reshape(-1)
        if depth.shape[0] != self._rays_cam.shape[0]:
            raise ValueError(f"depth has {obs.depth.shape}, camera is {cam.height}x{cam.width}")
        vs = spec.voxel_size
        inv = 1.0 / vs
        rot = camera_rotation(obs.pose.yaw, cam.tilt_deg)
        dirs = (self._rays_cam @ rot.T) * inv
        origin = np.array([spec.origin_x, spec.origin_y, spec.origin_z])
        cam_g = (camera_position(obs.pose, cam) - origin) * inv
        max_range = self.max_range if self.max_range is not None else cam.max_depth
        # per-frame stamp codes: 2f-1 free, 2f hit; fresh zero stamps when they would wrap
        self._frame += 1
        if self._frame > 127:
            self._stamp = np.zeros(self._stamp.shape, np.uint8)
            self._frame = 1
        code_hit, code_free = 2 * self._frame, 2 * self._frame - 1
        occ_flat = self.log_odds_occ.reshape(-1)
        self.last_steps = K.integrate_depth(
            occ_flat,
            self._stamp.reshape(-1),
            self._explored,
            self._obst,
            self._dirty,
            self.nz,
            self.ny,
            self.nx,
            cam_g,
            dirs,
            depth,
            self._t_start,
            float(max_range),
            code_hit,
            code_free,
            self.l_hit,
            self.l_miss,
            self.l_occ_min,
            self.l_occ_max,
            self.thr_occ,
            self._obst_lo,
            self._obst_hi,
            -self.floor_tolerance * inv,
            self._hit_vox,
            self._bbox,
        )
        self.n_updates += 1
        if detection is None:
            return
        s_goal = np.asarray(detection.s_goal, np.float32)
        s_recp = np.asarray(detection.s_recp, np.float32)
        skipped = None
        if self.goal_support_px > 0:
            # "find X on Y": a goal pixel is evidence only next to a receptacle pixel (the object
            # rests on it); an X elsewhere counts as a checked surface without the goal, or
            # (unsupported_goal=ignore) as no evidence at all this frame
            k = 2 * self.goal_support_px + 1
            support = ndimage.maximum_filter(s_recp, size=k, mode="constant")
            unsupported = support < self.goal_evidence
            if self._recp_seen is not None:
                unsupported = self._remembered_support(unsupported, s_goal)
            if self.unsupported_goal == "ignore":
                # the voxels such a pixel hits learn nothing this frame (a thin object shares
                # its voxel with the surface around it, whose pixels would count as a miss)
                skip = (unsupported & (s_goal >= self.goal_evidence)).reshape(-1)
                if skip.any():
                    skipped = self._hit_vox[skip]
                    skipped = np.unique(skipped[skipped >= 0])
            s_goal = np.where(unsupported, 0.0, s_goal).astype(np.float32)
        s_goal = s_goal.reshape(-1)
        s_recp = s_recp.reshape(-1)
        dist = depth * self._ray_norm  # Euclidean camera-to-hit distance
        vox, sg, sr, dd = K.aggregate_hits(
            self._hit_vox, s_goal, s_recp, dist, self._hkeys, self._hidx
        )
        if skipped is not None and skipped.size:
            keep = ~np.isin(vox, skipped)
            vox, sg, sr, dd = vox[keep], sg[keep], sr[keep], dd[keep]
        if vox.shape[0] == 0:
            return
        if self._recp_seen is not None:
            bump(self._hits_seen, vox)
            bump(self._recp_seen, vox[sr >= self.goal_evidence])
        like = self.likelihood
        if hasattr(like, "log_ratio"):
            delta = like.log_ratio(sg, sr, dd, self.p0)
        else:
            p = np.clip(like(sg, sr, dd, self.p0), 1e-9, 1 - 1e-9)
            delta = logit(p) - self.l0
        no_goal = sg < self.goal_evidence
        if self._goal_seen is not None:
            self._goal_seen[vox[~no_goal]] = True
        if self.checked_for_good is not None and self.checked_rule == "no_far_raise":
            self._checked[vox[~no_goal]] = False
            held = self._checked[vox]
            delta = np.where(held & (delta > 0), 0.0, delta)
            self._checked[vox[no_goal & (delta < 0) & (dd <= self.checked_for_good)]] = True
            if self._far_looks is not None:
                self._far_look(vox, no_goal, delta, dd)
        elif self.checked_for_good is not None and self.checked_rule == "seen_close":
            self._checked[vox[~no_goal]] = False
            close = no_goal & (dd <= self.checked_for_good)
            self._checked[vox[close & ~self._goal_seen[vox]]] = True
            held = self._checked[vox]
            delta = np.where(held & (delta > 0), 0.0, delta)
        if self.detected_miss_scale < 1:
            soft = self._goal_seen[vox] & no_goal & (delta < 0)
            delta = np.where(soft, delta * self.detected_miss_scale, delta)
        K.apply_prob(
            self._dprob.reshape(-1),
            vox,
            delta.astype(np.float32),
            no_goal,
            np.float32(self.dl_min),
            np.float32(self.dl_max),
            np.float32(self.dl_cap),
            self._dirty,
            self.ny,
            self.nx,
        )
        if self.checked_for_good is not None and self.checked_rule == "floor":
            self._keep_checked(vox, dd, no_goal)
        elif self.checked_for_good is not None and self.checked_rule == "seen_close":
            self._at_most_prior(vox[self._checked[vox]])  # checked: not promising
