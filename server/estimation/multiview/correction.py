"""Keypoint correction by the epipolar constraint (thesis eqs. 4.7-4.10).

Frame by frame (the recursion needs the corrected past), vectorised over every other axis
(people, joints): a pair whose Sampson distance is below τ is kept; otherwise each point is
tested against the other view's constant-velocity prediction and whichever fails is replaced
by its own prediction p̂_t = p̂_{t-1} + (p̂_{t-1} - p̂_{t-2}). A joint missing in one view is
filled the same way. Predictions coast at constant velocity for `coast` frames, then hold, and
give up (NaN) after `max_gap` frames without a confirmed point, so a lost joint never drifts
off across the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fundamental import sampson_distance


@dataclass(frozen=True)
class Correction:
    p1: np.ndarray  # corrected view-1 points, shape of the input
    p2: np.ndarray
    replaced1: np.ndarray  # bool (T, ...): the point was replaced by its prediction
    replaced2: np.ndarray


def _predict(prev: np.ndarray, prev2: np.ndarray, streak: np.ndarray, coast: int) -> np.ndarray:
    velocity = np.where(np.isfinite(prev2) & (streak[..., None] < coast), prev - prev2, 0.0)
    return prev + velocity


def correct(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, tau: float, coast: int = 3, max_gap: int = 10) -> Correction:
    """Correct (T, ..., 2) tracks seen by two views related by F (x2ᵀ F x1 = 0); τ in px."""
    p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
    q1, q2 = np.full_like(p1, np.nan), np.full_like(p2, np.nan)
    r1 = np.zeros(p1.shape[:-1], bool)
    r2 = np.zeros(p2.shape[:-1], bool)
    shape = p1.shape[1:-1]
    streak1, streak2 = np.zeros(shape, int), np.zeros(shape, int)
    nan = np.full(p1.shape[1:], np.nan)
    flat = (-1, 2)
    for t in range(len(p1)):
        prev1, prev2 = (q1[t - 1], q2[t - 1]) if t >= 1 else (nan, nan)
        old1, old2 = (q1[t - 2], q2[t - 2]) if t >= 2 else (nan, nan)
        pred1 = _predict(prev1, old1, streak1, coast)
        pred2 = _predict(prev2, old2, streak2, coast)

        def dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return sampson_distance(F, a.reshape(flat), b.reshape(flat)).reshape(shape)

        # A point the other view does not observe is kept: a prediction may fill a gap, but
        # it is too weak to overrule an observation.
        blind1 = ~np.isfinite(p2[t]).all(-1)
        blind2 = ~np.isfinite(p1[t]).all(-1)
        with np.errstate(invalid="ignore"):
            pair = dist(p1[t], p2[t]) < tau
            ok1 = pair | blind1 | (dist(p1[t], pred2) < tau)
            ok2 = pair | blind2 | (dist(pred1, p2[t]) < tau)
        q1[t] = np.where(ok1[..., None], p1[t], pred1)
        q2[t] = np.where(ok2[..., None], p2[t], pred2)
        r1[t] = ~ok1 & np.isfinite(pred1).all(-1)
        r2[t] = ~ok2 & np.isfinite(pred2).all(-1)
        streak1 = np.where(ok1, 0, streak1 + 1)
        streak2 = np.where(ok2, 0, streak2 + 1)
        q1[t][streak1 > max_gap] = np.nan
        q2[t][streak2 > max_gap] = np.nan
    return Correction(p1=q1, p2=q2, replaced1=r1, replaced2=r2)
