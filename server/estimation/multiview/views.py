"""N calibrated views in the reference camera's frame: projection, triangulation over every view
that sees a joint, the joint refinement of the cameras' poses, and the N-view observation the
SSGA refines the arm angles against.

Each camera's pose comes from its own pair with the reference camera (a calibration file, or
ESSAC and the limb-length scale), so all of them share the reference camera's frame and metres;
`refine` then makes the self-calibrated ones agree with each other too.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from server.estimation.arm_kernels import PERSPECTIVE
from server.estimation.arm_observation import ArmObservation
from server.estimation.keypoints import ARM_JOINTS

from .focal import FocalPrior, skew
from .triangulation import bone_lengths, triangulate_views
from .two_view import TwoViewGeometry


@dataclass(frozen=True)
class ViewSet:
    """Cameras (reference first, R = I, t = 0): x_v = R_v x_ref + t_v, pixels K_v x_v / z."""

    K: tuple[np.ndarray, ...]
    R: tuple[np.ndarray, ...]
    t: tuple[np.ndarray, ...]

    @classmethod
    def from_pairs(cls, pairs: list[TwoViewGeometry]) -> ViewSet:
        """The reference camera and the second camera of each metric pair (same reference)."""
        return cls((pairs[0].K1, *(g.K2 for g in pairs)), (np.eye(3), *(g.R for g in pairs)),
                   (np.zeros(3), *(g.t for g in pairs)))  # fmt: skip

    @property
    def P(self) -> np.ndarray:
        """(V, 3, 4) projection matrices."""
        return np.stack([K @ np.hstack([R, t[:, None]]) for K, R, t in zip(self.K, self.R, self.t, strict=True)])

    def fundamental(self, v: int, w: int) -> np.ndarray:
        """F with x_wᵀ F x_v = 0."""
        R = self.R[w] @ self.R[v].T
        F = np.linalg.inv(self.K[w]).T @ skew(self.t[w] - R @ self.t[v]) @ R @ np.linalg.inv(self.K[v])
        return F / np.linalg.norm(F)

    def triangulate(self, x: np.ndarray) -> np.ndarray:
        """(..., 3) reference-frame points from (V, ..., 2) pixels (NaN where < 2 views see it)."""
        return triangulate_views(self.P, x)

    def triangulate_in_front(self, x: np.ndarray) -> np.ndarray:
        """`triangulate`, with NaN for a point behind a camera that saw it: no camera sees
        behind itself, so such a point is a mismatched joint under a self-calibrated geometry
        (measured on the real clip: a wrist 7 m off, behind the reference camera, 5 frames)."""
        X = self.triangulate(x)
        with np.errstate(invalid="ignore"):
            behind = np.zeros(X.shape[:-1], dtype=bool)
            for v, (R, t) in enumerate(zip(self.R, self.t, strict=True)):
                behind |= np.isfinite(x[v]).all(-1) & ((X @ R[2] + t[2]) <= 0)
        return np.where(behind[..., None], np.nan, X)


def arm_observation(views: ViewSet, pixels: np.ndarray, shoulders: np.ndarray, lengths: np.ndarray) -> ArmObservation:
    """An ArmObservation with V perspective views for N people.

    pixels: (V, N, 17, 2) corrected pixels (NaN = masked: that view weighs zero); shoulders:
    (N, 2, 3) triangulated shoulders in the reference frame (the person frame is the reference
    camera's axes, as in the monocular case); lengths: (N, 2 sides, 2) [l1, l2] in the views'
    units. Lanes: 2 * person + side.
    """
    v_count, n = pixels.shape[:2]
    b = 2 * n
    target = pixels[:, :, ARM_JOINTS[:, 1:], :]  # (V, N, 2 sides, 2 joints, 2)
    target = target.transpose(1, 2, 0, 3, 4).reshape(b, v_count, 2, 2)
    weight = np.isfinite(target).all(-1).astype(float)
    target = np.nan_to_num(target)
    sh = shoulders.reshape(b, 3)
    rot = np.broadcast_to(np.stack(views.R), (b, v_count, 3, 3)).copy()
    trans = np.stack([sh @ R.T + t for R, t in zip(views.R, views.t, strict=True)], axis=1)
    intr = np.array([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]] for K in views.K])
    return ArmObservation(
        target=target,
        weight=weight,
        lengths=np.asarray(lengths, float).reshape(b, 2),
        side=np.tile([0, 1], n),
        rot=rot,
        trans=trans,
        anchor=np.zeros((b, v_count, 2)),
        intrinsics=np.broadcast_to(intr, (b, v_count, 4)).copy(),
        mode=np.full(v_count, PERSPECTIVE),
    )


def reprojection_errors(views: ViewSet, pixels: np.ndarray) -> np.ndarray:
    """(V, ...) pixel distance of each observation to the projection of its N-view triangulation."""
    X = views.triangulate(pixels)
    out = []
    for v, (K, R, t) in enumerate(zip(views.K, views.R, views.t, strict=True)):
        cam = X @ R.T + t
        proj = (cam @ K.T)[..., :2] / cam[..., 2:3]
        out.append(np.linalg.norm(proj - pixels[v], axis=-1))
    return np.stack(out)


def refine(views: ViewSet, pixels: np.ndarray, free: list[int], bones: np.ndarray, scale: float = 2.0,
           max_evaluations: int = 30, free_focals: tuple[int, ...] = (),
           focal_prior: FocalPrior | None = None) -> ViewSet:  # fmt: skip
    """The poses of the `free` cameras (and the focal lengths of the `free_focals` views, square
    pixels, principal point kept) refined together: every joint seen by two or more views is
    triangulated from all of them, and the robust (soft-L1, `scale` px) reprojection error in
    every view plus the limbs' deviation from their median lengths (1 px per 10 %) is minimised.

    pixels: (V, T, J, 2), NaN where a view has no trusted point; bones: (B, 2) along J. Pairwise
    self-calibration fits each camera to the reference alone; here each also has to agree with
    the others, and a focal length is judged by the whole window's perspective (the limbs'
    rigidity as they move in depth) instead of one pair's consensus. The overall scale is not
    observable (the caller re-fixes it by the limbs). A `focal_prior` adds one residual per free
    focal length, z × the start's rms reprojection error (so z² weighs as the prior's against
    the reprojection errors' noise).
    """
    start = [cv2.Rodrigues(views.R[v])[0].ravel() for v in free]
    focal0 = np.array([views.K[v][0, 0] for v in free_focals])
    x0 = np.concatenate([*(np.r_[r, views.t[v]] for r, v in zip(start, free, strict=True)), np.zeros(len(free_focals))])
    if focal_prior is not None and free_focals:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            # rms of 2D residuals from their median (1.18 σ for a 2D Gaussian; rms √2 σ)
            noise = 1.2 * float(np.nanmedian(reprojection_errors(views, pixels)))
        sizes = [2 * views.K[v][:2, 2] for v in free_focals]  # principal point at the image centre

    def unpack(x: np.ndarray) -> ViewSet:
        R, t, K = list(views.R), list(views.t), list(views.K)
        for i, v in enumerate(free):
            R[v], t[v] = cv2.Rodrigues(x[6 * i : 6 * i + 3])[0], x[6 * i + 3 : 6 * i + 6]
        for i, v in enumerate(free_focals):  # log-parametrised: a relative change, always positive
            K[v] = K[v].copy()
            K[v][0, 0] = K[v][1, 1] = focal0[i] * np.exp(x[6 * len(free) + i])
        return ViewSet(tuple(K), tuple(R), tuple(t))

    def residuals(x: np.ndarray) -> np.ndarray:
        vs = unpack(x)
        with np.errstate(all="ignore"):
            reprojection = reprojection_errors(vs, pixels)
            lengths = bone_lengths(vs.triangulate(pixels), bones)
            rel = lengths / np.nanmedian(lengths, axis=0) - 1.0
        out = [reprojection.ravel(), 10.0 * rel.ravel()]
        if focal_prior is not None and free_focals:
            z = [focal_prior.z(vs.K[v][0, 0], *size) for v, size in zip(free_focals, sizes, strict=True)]
            out.append(noise * np.array(z))
        return np.nan_to_num(np.concatenate(out), nan=0.0)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = least_squares(residuals, x0, loss="soft_l1", f_scale=scale, max_nfev=max_evaluations, x_scale="jac")
    return unpack(fit.x)
