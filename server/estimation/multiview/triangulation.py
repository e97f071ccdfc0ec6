"""Linear (DLT) triangulation of many points from two views at once.

Batched over any leading axes (people, frames, joints) so one call serves a whole frame of a
room; NaN in either view gives NaN.
"""

from __future__ import annotations

import numpy as np


def triangulate(P1: np.ndarray, P2: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """3D points (..., 3) from pixels (..., 2) in two views with 3x4 projections P1, P2."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    ok = np.isfinite(x1).all(-1) & np.isfinite(x2).all(-1)
    a1, a2 = np.where(ok[..., None], x1, 0.0), np.where(ok[..., None], x2, 0.0)
    A = np.stack(
        [
            a1[..., 0:1] * P1[2] - P1[0],
            a1[..., 1:2] * P1[2] - P1[1],
            a2[..., 0:1] * P2[2] - P2[0],
            a2[..., 1:2] * P2[2] - P2[1],
        ],
        axis=-2,
    )
    # Inhomogeneous least squares (W = 1): a batched 3x3 solve is far cheaper than a batched
    # SVD of every 4x4 system, and people are never at infinity.
    M, rhs = A[..., :3], -A[..., 3]
    normal = np.swapaxes(M, -1, -2) @ M
    normal[~ok] = np.eye(3)
    points = np.linalg.solve(normal, (np.swapaxes(M, -1, -2) @ rhs[..., None]))[..., 0]
    points[~ok] = np.nan
    return points


def bone_lengths(points: np.ndarray, bones: np.ndarray) -> np.ndarray:
    """Lengths (..., B) of bones given as (B, 2) joint index pairs into points (..., J, 3)."""
    return np.linalg.norm(points[..., bones[:, 1], :] - points[..., bones[:, 0], :], axis=-1)
