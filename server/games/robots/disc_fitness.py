"""Eq. 5.1 of the thesis, exactly and for many candidate discs at once.

f(x, y, r) = sum over pixels inside the disc of lambda1 * (I - lambda2): bright tape pixels add,
dark floor pixels subtract, so the fitness peaks when the disc covers a bright ball and no more.
Row-wise prefix sums (from OpenCV's integral image) make one disc cost one subtraction per
image row it spans; the loop over candidates (any array shape) is compiled with numba, because
numpy's fancy indexing spent most of the tracker's time building temporaries.
Coordinates are continuous: pixel (i, j) spans [i, i+1) x [j, j+1); a disc includes the pixels
whose centres lie within r of the centre of the pixel holding the disc's centre.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np


def row_prefix(image: np.ndarray) -> np.ndarray:
    """Prefix sums of grey values along each row, with a leading zero column: (H, W + 1)."""
    return np.diff(cv2.integral(image), axis=0)


def disc_fitness(
    prefix: np.ndarray, x: np.ndarray, y: np.ndarray, r: np.ndarray, lambda1: float, lambda2: float
) -> np.ndarray:
    """Eq. 5.1 for discs with centres (x, y) and radii r (arrays of one shape)."""
    x, y, r = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(r, float))
    out = _disc_sums(prefix, x.ravel(), y.ravel(), r.ravel(), float(lambda1), float(lambda2))
    return out.reshape(x.shape)


@numba.njit(cache=True, nogil=True)
def _disc_sums(
    prefix: np.ndarray, x: np.ndarray, y: np.ndarray, r: np.ndarray, lambda1: float, lambda2: float
) -> np.ndarray:
    h, w1 = prefix.shape
    out = np.empty(x.size)
    for k in range(x.size):
        cx = int(np.floor(x[k]))
        cy = int(np.floor(y[k]))
        rk = r[k]
        reach = int(np.floor(rk))
        total = 0.0
        for dy in range(-reach, reach + 1):
            row = cy + dy
            if row < 0 or row >= h:
                continue
            half = int(np.floor(np.sqrt(max(rk * rk - dy * dy, 0.0))))
            right = min(max(cx + half + 1, 0), w1 - 1)
            left = min(max(cx - half, 0), w1 - 1)
            total += (prefix[row, right] - prefix[row, left]) - lambda2 * (right - left)
        out[k] = lambda1 * total
    return out
