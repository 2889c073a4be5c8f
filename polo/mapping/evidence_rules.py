"""The evidence rules of :class:`polo.mapping.voxel_map.Voxel3DMapper` beyond the paper's eq. (2),
as a mixin over the mapper's state: a receptacle remembered from earlier frames supporting a goal
pixel (``support_memory``), the far looks that check a surface (``far_checks``) and the
permanent check of the "floor" rule (``checked_for_good``)."""

from __future__ import annotations

import numpy as np


def bump(counts: np.ndarray, idx: np.ndarray) -> None:
    """Add one to the saturating uint8 ``counts`` at the (unique) flat indices ``idx``."""
    counts[idx] = np.minimum(counts[idx], 254) + 1


class EvidenceRules:
    """Per-frame helpers of :meth:`Voxel3DMapper.update`; they read and write its arrays."""

    def _remembered_support(self, unsupported: np.ndarray, s_goal: np.ndarray) -> np.ndarray:
        """``unsupported`` less the goal pixels whose hit voxel has a voxel earlier frames
        detected as receptacle (in ``support_memory_frames`` frames at least and at least
        ``support_memory_share`` of the frames that hit it) in its neighbourhood
        (``support_memory``)."""
        pix = np.flatnonzero(unsupported.reshape(-1) & (s_goal.reshape(-1) >= self.goal_evidence))
        if pix.size == 0:
            return unsupported
        hv = self._hit_vox[pix]
        ok = hv >= 0
        if not ok.any():
            return unsupported
        uv, inv = np.unique(hv[ok], return_inverse=True)
        ny, nx = self.ny, self.nx
        zyx = np.stack([uv // (ny * nx), (uv // nx) % ny, uv % nx], 1)
        nb = zyx[:, None, :] + self._memory_offsets[None, :, :]  # (voxels, offsets, 3)
        inside = ((nb >= 0) & (nb < np.array([self.nz, ny, nx]))).all(-1)
        flat = (nb[..., 0] * ny + nb[..., 1]) * nx + nb[..., 2]
        flat = np.where(inside, flat, 0)
        lab = self._recp_seen[flat].astype(np.float32)
        held = ((lab >= self.support_memory_frames)
                & (lab >= self.support_memory_share * self._hits_seen[flat]) & inside)
        held = held.any(1)
        out = unsupported.reshape(-1).copy()
        out[pix[np.flatnonzero(ok)[held[inv]]]] = False
        return out.reshape(unsupported.shape)

    def _far_look(self, vox: np.ndarray, no_goal: np.ndarray, delta: np.ndarray,
                  dist: np.ndarray) -> None:
        """``far_checks``: count this frame's raising looks from within ``checked_for_good`` at
        voxels without a goal detection (a detection resets the count); a voxel that reaches
        ``far_checks`` is checked and drops to at most the prior (``delta`` is zeroed there, so
        this frame raises it no more)."""
        self._far_looks[vox[~no_goal]] = 0
        far = no_goal & (delta > 0) & (dist <= self.checked_for_good) & ~self._goal_seen[vox]
        bump(self._far_looks, vox[far])
        done = far & (self._far_looks[vox] >= self.far_checks)
        if done.any():
            hit = vox[done]
            self._checked[hit] = True
            self._at_most_prior(hit)
            delta[done] = 0.0

    def _at_most_prior(self, vox: np.ndarray) -> None:
        """Lower the voxels ``vox`` to the prior where they are above it (a checked surface)."""
        dp = self._dprob.reshape(-1)
        dp[vox] = np.minimum(dp[vox], np.float32(0.0))

    def _keep_checked(self, vox: np.ndarray, dist: np.ndarray, no_goal: np.ndarray) -> None:
        """``checked_for_good``: flag the voxels hit from within the distance without a goal
        detection, un-flag those with one, and hold every flagged voxel hit this frame at p_min."""
        close = no_goal & (dist <= self.checked_for_good)
        self._checked[vox[close]] = True
        self._checked[vox[~no_goal]] = False
        held = vox[self._checked[vox]]
        self._dprob.reshape(-1)[held] = np.float32(self.dl_min)

