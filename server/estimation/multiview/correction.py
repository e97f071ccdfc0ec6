"""Keypoint correction by the epipolar constraint (thesis eqs. 4.7-4.10), for two or more views.

Frame by frame (the recursion needs the corrected past), vectorised over every other axis
(people, joints). Two views (the thesis): a pair whose Sampson distance is below τ is kept;
otherwise each point is tested against the other view's constant-velocity prediction and
whichever fails is replaced by its own prediction p̂_t = p̂_{t-1} + (p̂_{t-1} - p̂_{t-2}). With three
or more views a point is judged by the views that see it: it is kept when it passes the gate
against at least half of them, else it is the bad one (one wrong point fails against every
other view, a right point only against the wrong one). A point that only one other view sees
falls back to the two-view rule. A joint missing in a view another view sees is filled by the
prediction. Predictions coast at constant velocity for `coast` frames, then hold, and give up
(NaN) after `max_gap` frames without a confirmed point, so a lost joint never drifts off.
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


@dataclass(frozen=True)
class ViewsCorrection:
    points: np.ndarray  # (V, T, ..., 2) corrected points
    replaced: np.ndarray  # (V, T, ...) bool: replaced by the prediction (or filled)


def _predict(prev: np.ndarray, prev2: np.ndarray, streak: np.ndarray, coast: int) -> np.ndarray:
    velocity = np.where(np.isfinite(prev2) & (streak[..., None] < coast), prev - prev2, 0.0)
    return prev + velocity


def correct_views(
    points: np.ndarray,
    fundamentals: dict[tuple[int, int], np.ndarray],
    taus: dict[tuple[int, int], float],
    coast: int = 3,
    max_gap: int = 10,
) -> ViewsCorrection:
    """Correct (V, T, ..., 2) tracks. fundamentals[(v, w)] (v < w) relates view v to view w
    (x_wᵀ F x_v = 0) with gate taus[(v, w)] px; a pair without an F casts no vote."""
    p = np.asarray(points, float)
    views, frames = p.shape[:2]
    shape = p.shape[2:-1]
    q = np.full_like(p, np.nan)
    replaced = np.zeros(p.shape[:-1], bool)
    streak = np.zeros((views,) + shape, int)
    nan = np.full(p.shape[2:], np.nan)
    pairs = [(v, w) for (v, w) in fundamentals if v != w]

    def dist(v: int, w: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Sampson distance of a point a in view v and b in view w."""
        F = fundamentals[(v, w)] if (v, w) in fundamentals else fundamentals[(w, v)].T
        return sampson_distance(F, a.reshape(-1, 2), b.reshape(-1, 2)).reshape(shape)

    for t in range(frames):
        pred = np.stack([
            _predict(q[v, t - 1] if t >= 1 else nan, q[v, t - 2] if t >= 2 else nan, streak[v], coast)
            for v in range(views)
        ])  # fmt: skip
        seen = np.isfinite(p[:, t]).all(-1)  # (V, ...)
        support = np.zeros((views,) + shape, int)  # observations this point agrees with
        observers = np.zeros((views,) + shape, int)  # other views seeing the joint
        rescue = np.zeros((views,) + shape, bool)  # agrees with a partner's prediction
        with np.errstate(invalid="ignore"):
            for v, w in pairs:
                tau = taus[(v, w)]
                agree = dist(v, w, p[v, t], p[w, t]) < tau
                support[v] += agree
                support[w] += agree
                observers[v] += seen[w]
                observers[w] += seen[v]
                # Two-view rule (used where only one other view sees the joint).
                rescue[v] |= seen[w] & (dist(v, w, p[v, t], pred[w]) < tau)
                rescue[w] |= seen[v] & (dist(v, w, pred[v], p[w, t]) < tau)
        ok = (observers == 0) | np.where(observers >= 2, 2 * support >= observers, (support >= 1) | rescue)
        q[:, t] = np.where(ok[..., None], p[:, t], pred)
        replaced[:, t] = ~ok & np.isfinite(pred).all(-1)
        streak = np.where(ok, 0, streak + 1)
        q[:, t][streak > max_gap] = np.nan
    return ViewsCorrection(q, replaced)


def correct(F: np.ndarray, p1: np.ndarray, p2: np.ndarray, tau: float, coast: int = 3, max_gap: int = 10) -> Correction:
    """Correct (T, ..., 2) tracks seen by two views related by F (x2ᵀ F x1 = 0); τ in px."""
    fixed = correct_views(np.stack([p1, p2]), {(0, 1): F}, {(0, 1): tau}, coast, max_gap)
    return Correction(fixed.points[0], fixed.points[1], fixed.replaced[0], fixed.replaced[1])
