"""Linear (DLT) triangulation of many points from two or more views at once.

Batched over any leading axes (people, frames, joints) so one call serves a whole frame of a
room. Each point uses every view that sees it; fewer than two such views give NaN.
"""

from __future__ import annotations

import numpy as np


def triangulate_views(P: np.ndarray, x: np.ndarray) -> np.ndarray:
    """3D points (..., 3) from pixels x (V, ..., 2) in V views with projections P (V, 3, 4)."""
    P, x = np.asarray(P, float), np.asarray(x, float)
    views, shape = x.shape[0], x.shape[1:-1]
    flat = x.reshape(views, -1, 2)
    ok = np.isfinite(flat).all(-1)  # (V, N)
    a = np.where(ok[..., None], flat, 0.0)
    # Two DLT rows per view, (V, N, 2, 4); a view that does not see the point weighs zero.
    rows = a[..., :, None] * P[:, None, 2:3, :] - P[:, None, :2, :]
    rows = rows * ok[..., None, None]
    # Inhomogeneous least squares (W = 1): a batched 3x3 solve is far cheaper than a batched
    # SVD of every 2V x 4 system, and people are never at infinity.
    A = rows.transpose(1, 0, 2, 3).reshape(-1, 2 * views, 4)  # (N, 2V, 4)
    M, rhs = A[..., :3], -A[..., 3:]
    Mt = np.swapaxes(M, -1, -2)
    normal, moment = Mt @ M, (Mt @ rhs)[..., 0]
    enough = ok.sum(0) >= 2
    normal[~enough] = np.eye(3)
    points = np.linalg.solve(normal, moment[..., None])[..., 0]
    points[~enough] = np.nan
    return points.reshape(shape + (3,))


def triangulate(P1: np.ndarray, P2: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """3D points (..., 3) from pixels (..., 2) in two views with 3x4 projections P1, P2."""
    x1, x2 = np.broadcast_arrays(np.asarray(x1, float), np.asarray(x2, float))
    return triangulate_views(np.stack([P1, P2]), np.stack([x1, x2]))


def bone_lengths(points: np.ndarray, bones: np.ndarray) -> np.ndarray:
    """Lengths (..., B) of bones given as (B, 2) joint index pairs into points (..., J, 3)."""
    return np.linalg.norm(points[..., bones[:, 1], :] - points[..., bones[:, 0], :], axis=-1)
