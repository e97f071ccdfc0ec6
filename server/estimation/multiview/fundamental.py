"""Fundamental matrix from point correspondences: normalised 8-point and Sampson distance.

Convention (Hartley & Zisserman, OpenCV): x2ᵀ F x1 = 0 for a point x1 in view 1 and its partner x2
in view 2, so that E = K2ᵀ F K1. SPEC §6 writes p1ᵀ F p2 = 0, which is the transpose of this F.
All functions are batched: a leading axis of F (B, 3, 3) scores B hypotheses at once.
"""

from __future__ import annotations

import numpy as np

from .kernels import thinned

MIN_POINTS = 8


class DegenerateCorrespondences(ValueError):
    """Too few or too poorly spread correspondences to determine F (reported, never guessed)."""


def normalising_transform(points: np.ndarray) -> np.ndarray:
    """Hartley normalisation (..., N, 2) -> (..., 3, 3): centroid to 0, mean distance √2."""
    centre = points.mean(axis=-2)
    dist = np.linalg.norm(points - centre[..., None, :], axis=-1).mean(axis=-1)
    scale = np.sqrt(2.0) / np.maximum(dist, 1e-12)
    T = np.zeros(points.shape[:-2] + (3, 3))
    T[..., 0, 0] = T[..., 1, 1] = scale
    T[..., :2, 2] = -scale[..., None] * centre
    T[..., 2, 2] = 1.0
    return T


def homogeneous(points: np.ndarray) -> np.ndarray:
    return np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1)


def design_matrix(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Rows of the linear system A f = 0 for (..., N, 2) normalised points -> (..., N, 9)."""
    h1, h2 = homogeneous(x1), homogeneous(x2)
    return (h2[..., :, None] * h1[..., None, :]).reshape(x1.shape[:-1] + (9,))


def enforce_rank2(F: np.ndarray) -> np.ndarray:
    U, s, Vt = np.linalg.svd(F)
    s[..., 2] = 0.0
    return (U * s[..., None, :]) @ Vt


def eight_point(p1: np.ndarray, p2: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Normalised 8-point F from (..., N, 2) pixel correspondences, N >= 8; rank 2, ‖F‖ = 1.

    `weights` (..., N) weighs each equation (0 drops it), which lets ESSAC refit on its consensus
    set without gathering ragged index lists.
    """
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    if p1.shape != p2.shape or p1.shape[-1] != 2 or p1.shape[-2] < MIN_POINTS:
        raise DegenerateCorrespondences(
            f"need two matching (..., N>={MIN_POINTS}, 2) point arrays, got {p1.shape} and {p2.shape}"
        )
    T1, T2 = normalising_transform(p1), normalising_transform(p2)
    n1 = homogeneous(p1) @ np.swapaxes(T1, -1, -2)
    n2 = homogeneous(p2) @ np.swapaxes(T2, -1, -2)
    A = design_matrix(n1[..., :2], n2[..., :2])
    if weights is not None:
        A = A * weights[..., None]
    _, _, Vt = np.linalg.svd(A, full_matrices=False) if A.shape[-2] >= 9 else np.linalg.svd(A)
    F = enforce_rank2(Vt[..., -1, :].reshape(A.shape[:-2] + (3, 3)))
    F = np.swapaxes(T2, -1, -2) @ F @ T1
    return F / np.linalg.norm(F, axis=(-2, -1), keepdims=True)


def sampson_distance(F: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """First-order geometric distance in pixels of (..., N, 2) pairs to F's epipolar geometry.

    F may carry leading batch axes that broadcast against the points' leading axes: F (B, 3, 3)
    with points (N, 2) gives (B, N). NaN points give NaN.
    """
    h1, h2 = homogeneous(np.asarray(p1, float)), homogeneous(np.asarray(p2, float))
    Fx1 = h1 @ np.swapaxes(F, -1, -2)  # matmul (BLAS), much faster than einsum here
    Ftx2 = h2 @ F
    num = (h2 * Fx1).sum(axis=-1)
    den = Fx1[..., 0] ** 2 + Fx1[..., 1] ** 2 + Ftx2[..., 0] ** 2 + Ftx2[..., 1] ** 2
    return np.abs(num) / np.sqrt(np.maximum(den, 1e-300))


def spread_problem(
    p1: np.ndarray,
    p2: np.ndarray,
    min_ratio: float = 2.0,
    cell: float = 10.0,
    min_distinct: int = 3 * MIN_POINTS,
) -> str | None:
    """Why (N, 2) inlier correspondences cannot determine F, or None when they can.

    Repeats of one pose add no geometry (only averaged noise), so pairs closer than `cell` px
    (in (x1, y1, x2, y2)) to one already kept are dropped first. A person standing still then
    leaves only their few joints; a person facing both cameras is nearly planar, so a whole
    family of F (a homography plus any epipole) fits and the 8-point system has a
    3-dimensional near-null space: its 7th singular value sinks to the level of the 9th.
    """
    ok = np.isfinite(p1).all(-1) & np.isfinite(p2).all(-1)
    pairs = thinned(np.hstack([p1[ok], p2[ok]]), cell)
    p1, p2 = pairs[:, :2], pairs[:, 2:]
    if len(p1) < min_distinct:
        return f"only {len(p1)} distinct correspondences (need {min_distinct}): the person barely moves"
    T1, T2 = normalising_transform(p1), normalising_transform(p2)
    n1 = (homogeneous(p1) @ T1.T)[:, :2]
    n2 = (homogeneous(p2) @ T2.T)[:, :2]
    s = np.linalg.svd(design_matrix(n1, n2), compute_uv=False)
    if s[6] < 1e-9 * s[0] or s[6] < min_ratio * s[8]:
        return (
            f"correspondences are nearly degenerate (7th singular value {s[6] / s[0]:.1e} of "
            f"the 1st, {s[6] / max(s[8], 1e-300):.2g}x the 9th): the points lie close to a "
            "plane; more varied arm motion is needed"
        )
    return None
