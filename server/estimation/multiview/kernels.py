"""Numba kernels of ESSAC's hot loop and of the degeneracy test.

A generation solves ~50 minimal 8-point systems and scores each F against ~700 correspondences;
in numpy that is a batched SVD per generation and (B, N, 3) temporaries several times over, here
two compiled passes with no temporaries. `thinned` is the greedy repeat filter of
`spread_problem` (a Python loop over every pair before).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def msac_costs(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, threshold: float) -> np.ndarray:
    """(B,) sum over the (N, 2) finite pairs of min(Sampson distance², threshold²) for each
    F (B, 3, 3) with x2ᵀ F x1 = 0; inf for a hypothesis that is not finite."""
    t2 = threshold * threshold
    out = np.empty(F.shape[0])
    for b in range(F.shape[0]):
        f = F[b]
        if not np.isfinite(f).all():
            out[b] = np.inf
            continue
        total = 0.0
        for i in range(p1.shape[0]):
            x1, y1, x2, y2 = p1[i, 0], p1[i, 1], p2[i, 0], p2[i, 1]
            a0 = f[0, 0] * x1 + f[0, 1] * y1 + f[0, 2]
            a1 = f[1, 0] * x1 + f[1, 1] * y1 + f[1, 2]
            a2 = f[2, 0] * x1 + f[2, 1] * y1 + f[2, 2]
            b0 = f[0, 0] * x2 + f[1, 0] * y2 + f[2, 0]
            b1 = f[0, 1] * x2 + f[1, 1] * y2 + f[2, 1]
            num = x2 * a0 + y2 * a1 + a2
            den = a0 * a0 + a1 * a1 + b0 * b0 + b1 * b1
            d2 = num * num / den if den > 1e-300 else t2
            total += d2 if d2 < t2 else t2
        out[b] = total
    return out


@njit(cache=True)
def _null_vector(A: np.ndarray) -> np.ndarray:
    """Unit null vector of an (8, 9) system by Gaussian elimination with partial pivoting (the
    9th column is free); zeros when the system is rank-deficient."""
    M = A.copy()
    rows, cols = M.shape
    pivots = np.full(rows, -1)
    r = 0
    for c in range(cols):
        if r == rows:
            break
        p = r + np.argmax(np.abs(M[r:, c]))
        if abs(M[p, c]) < 1e-12:
            continue
        if p != r:
            tmp = M[r].copy()
            M[r] = M[p]
            M[p] = tmp
        M[r] /= M[r, c]
        for i in range(rows):
            if i != r:
                M[i] -= M[i, c] * M[r]
        pivots[r] = c
        r += 1
    f = np.zeros(cols)
    if r < rows:
        return f
    free = cols - 1
    for c in range(cols):  # the one column without a pivot
        if not (pivots == c).any():
            free = c
    f[free] = 1.0
    for i in range(rows):
        f[pivots[i]] = -M[i, free]
    return f / np.sqrt((f * f).sum())


@njit(cache=True)
def minimal_eight_point(p1: np.ndarray, p2: np.ndarray, sets: np.ndarray) -> np.ndarray:
    """Normalised 8-point F (B, 3, 3), rank 2, unit norm, of each sample set (B, 8) of indices
    into the (N, 2) pairs; NaN for a degenerate set. One compiled pass instead of a batched
    SVD of every 8 x 9 system (ESSAC's hot loop)."""
    out = np.empty((sets.shape[0], 3, 3))
    k = sets.shape[1]
    A = np.empty((k, 9))
    for b in range(sets.shape[0]):
        T = np.zeros((2, 3, 3))
        for v, pts in enumerate((p1, p2)):
            cx, cy = 0.0, 0.0
            for j in range(k):
                cx += pts[sets[b, j], 0]
                cy += pts[sets[b, j], 1]
            cx, cy = cx / k, cy / k
            dist = 0.0
            for j in range(k):
                dist += np.sqrt((pts[sets[b, j], 0] - cx) ** 2 + (pts[sets[b, j], 1] - cy) ** 2)
            s = np.sqrt(2.0) / max(dist / k, 1e-12)
            T[v, 0, 0] = T[v, 1, 1] = s
            T[v, 0, 2], T[v, 1, 2], T[v, 2, 2] = -s * cx, -s * cy, 1.0
        for j in range(k):
            i = sets[b, j]
            x1 = T[0, 0, 0] * p1[i, 0] + T[0, 0, 2]
            y1 = T[0, 1, 1] * p1[i, 1] + T[0, 1, 2]
            x2 = T[1, 0, 0] * p2[i, 0] + T[1, 0, 2]
            y2 = T[1, 1, 1] * p2[i, 1] + T[1, 1, 2]
            A[j, 0], A[j, 1], A[j, 2] = x2 * x1, x2 * y1, x2
            A[j, 3], A[j, 4], A[j, 5] = y2 * x1, y2 * y1, y2
            A[j, 6], A[j, 7], A[j, 8] = x1, y1, 1.0
        f = _null_vector(A)
        if not (f != 0.0).any():
            out[b] = np.nan
            continue
        U, sv, Vt = np.linalg.svd(f.reshape(3, 3))
        F = U @ np.diag(np.array([sv[0], sv[1], 0.0])) @ Vt
        F = T[1].T @ F @ T[0]
        out[b] = F / np.sqrt((F * F).sum())
    return out


@njit(cache=True)
def thinned(points: np.ndarray, radius: float) -> np.ndarray:
    """Greedy subset of (N, D) points in which no two are closer than `radius`."""
    kept = np.empty_like(points)
    n = 0
    r2 = radius * radius
    for q in range(points.shape[0]):
        far = True
        for i in range(n):
            d = 0.0
            for c in range(points.shape[1]):
                d += (kept[i, c] - points[q, c]) ** 2
            if d < r2:
                far = False
                break
        if far:
            kept[n] = points[q]
            n += 1
    return kept[:n]
