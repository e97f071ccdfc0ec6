"""Dynamic time warping of multi-dimensional angle trajectories (SPEC §4, eqs. 3.38-3.42).

`dtw` is the full alignment with Euclidean local cost (0 = identical); `OpenEndAligner` is the
online, open-end variant that DTW-SSGA uses to find which template index the latest frame has
reached, updated in O(template length) per frame. Kernels are compiled with numba; the benchmark
bench/dtw.py compares them with dtaidistance for equality and speed.
"""

from __future__ import annotations

import numba
import numpy as np


def _as_series(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    x = x.reshape(len(x), -1) if x.ndim != 2 else x
    return np.ascontiguousarray(x)


@numba.njit(cache=True)
def _dtw(a, b, window, squared):
    n, m = a.shape[0], b.shape[0]
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        lo = 1 if window < 0 else max(1, i - window)
        hi = m if window < 0 else min(m, i + window)
        for j in range(lo, hi + 1):
            s = 0.0
            for k in range(a.shape[1]):
                d = a[i - 1, k] - b[j - 1, k]
                s += d * d
            acc[i, j] = (s if squared else np.sqrt(s)) + min(acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])
    return acc


def dtw(a: np.ndarray, b: np.ndarray, window: int | None = None, cost: str = "euclidean") -> float:
    """DTW distance between series (n, d) and (m, d) (any trailing shape is flattened).

    cost="euclidean" sums Euclidean local distances (the thesis, eq. 3.42); cost="squared" sums
    squared distances and returns the square root (dtaidistance's convention).
    """
    a, b = _as_series(a), _as_series(b)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"series dimensions differ: {a.shape[1]} vs {b.shape[1]}")
    if len(a) == 0 or len(b) == 0:
        raise ValueError("DTW needs two non-empty series")
    if window is not None:
        window = max(window, abs(len(a) - len(b)))
    if cost not in ("euclidean", "squared"):
        raise ValueError(f"unknown cost {cost!r}")
    total = float(_dtw(a, b, -1 if window is None else window, cost == "squared")[-1, -1])
    return float(np.sqrt(total)) if cost == "squared" else total


def dtw_path(a: np.ndarray, b: np.ndarray) -> tuple[float, list[tuple[int, int]]]:
    """Distance and the optimal warping path as (i, j) pairs from (0, 0) to (n-1, m-1)."""
    a, b = _as_series(a), _as_series(b)
    acc = _dtw(a, b, -1, False)
    i, j = len(a), len(b)
    path = [(i - 1, j - 1)]
    while (i, j) != (1, 1):
        moves = ((acc[i - 1, j - 1], i - 1, j - 1), (acc[i - 1, j], i - 1, j), (acc[i, j - 1], i, j - 1))
        _, i, j = min(moves, key=lambda t: t[0])
        path.append((i - 1, j - 1))
    return float(acc[-1, -1]), path[::-1]


@numba.njit(cache=True)
def _advance(col, template, x, first, steps):
    """Next row of the accumulated cost: col is row i-1 (all inf before the first frame).

    One query frame may advance the template by 0..2*steps indices at no extra cost (steps is how
    many template frames the query's sampling interval spans), or further through horizontal
    moves that pay the local cost of every index they pass.
    """
    m = template.shape[0]
    new = np.empty(m)
    for j in range(m):
        s = 0.0
        for k in range(template.shape[1]):
            d = x[k] - template[j, k]
            s += d * d
        if first:
            best = 0.0 if j == 0 else new[j - 1]
        else:
            best = np.inf
            for k in range(max(0, j - 2 * steps), j + 1):
                best = min(best, col[k])
            if j > 0:
                best = min(best, new[j - 1])
        new[j] = np.sqrt(s) + best
    return new


class OpenEndAligner:
    """Online open-end DTW: after each frame, the template index the performance has reached.

    The query (the frames so far) must be matched from its start; the template may end anywhere
    (open end), so the index is argmin_j D(t, j). Every path to (t, j) pays one local cost per query
    frame (plus one per extra horizontal move), so the costs are comparable across j without a
    length normalisation. Frames sampled sparsely say so with `steps`, so that the expected advance
    is not paid for as a run of horizontal moves (which made the alignment lag by one interval).
    """

    def __init__(self, template: np.ndarray):
        self.template = _as_series(template)
        self.col: np.ndarray | None = None
        self.frames = 0

    def push(self, x: np.ndarray, steps: int = 1) -> int:
        """Add the next performed frame; `steps` = template frames since the previous one."""
        x = np.ascontiguousarray(np.asarray(x, dtype=np.float64).ravel())
        first = self.col is None
        prev = np.full(len(self.template), np.inf) if first else self.col
        self.col = _advance(prev, self.template, x, first, max(1, int(steps)))
        self.frames += 1
        return int(np.argmin(self.col))

    def reset(self) -> None:
        self.col = None
        self.frames = 0
