"""Bad multi-camera input, detected before it can corrupt the geometry.

- a frozen camera: it keeps sending frames but the keypoints stop changing (a hung capture
  loop re-sending its last result); those frames are treated as missing, so the person falls
  back to one view until the camera moves again;
- keypoints outside the declared image: the camera's resolution in the header is not the one
  the keypoints were measured in, so its principal point (the image centre) is unknown and
  self-calibration must not use it;
- swapped camera ids: after calibration, frames whose pairs fit Fᵀ much better than F came
  from the other phone and are swapped back; between two non-reference cameras, frames where
  each camera's points fit the other's geometry far better than its own.
"""

from __future__ import annotations

import warnings

import numpy as np

from .correspondences import CameraTrack
from .fundamental import sampson_distance

FROZEN_FRAMES = 5  # identical consecutive frames before a camera counts as frozen
OUTSIDE_MARGIN = 0.1  # fraction of the image a keypoint may lie outside it (detector slack)
OUTSIDE_SHARE = 0.05  # share of keypoints outside the declared image that raises the alarm
SWAP_FRAMES = 3  # consecutive frames fitting Fᵀ better before a swap is believed
SWAP_RATIO = 4.0


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index pairs of the True runs of a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def frozen_frames(track: CameraTrack, min_run: int = FROZEN_FRAMES) -> np.ndarray:
    """(N,) True for frames that repeat the previous keypoints exactly, in runs of at least
    `min_run` repeats (a still person still jitters by a fraction of a pixel)."""
    kp = track.keypoints
    same = np.zeros(len(kp), bool)
    if len(kp) > 1:
        diff = np.abs(kp[1:] - kp[:-1])
        seen = np.isfinite(kp[1:]).any(axis=(1, 2, 3))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            same[1:] = seen & (np.nanmax(diff.reshape(len(diff), -1), axis=1) < 1e-6)
    out = np.zeros_like(same)
    for start, stop in runs(same):
        if stop - start >= min_run:
            out[start:stop] = True
    return out


def outside_share(track: CameraTrack, width: int, height: int) -> float:
    """Share of the track's keypoints lying outside the declared image (with the margin)."""
    xy = track.keypoints.reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(-1)]
    if not len(xy):
        return 0.0
    mx, my = OUTSIDE_MARGIN * width, OUTSIDE_MARGIN * height
    out = (xy[:, 0] < -mx) | (xy[:, 0] > width + mx) | (xy[:, 1] < -my) | (xy[:, 1] > height + my)
    return float(out.mean())


def swapped_frames(
    F: np.ndarray, p1: np.ndarray, p2: np.ndarray, tau: float, p2_swapped: np.ndarray | None = None
) -> np.ndarray:
    """(T,) True where the views' data fit Fᵀ (roles exchanged) far better than F.

    p1, p2: (T, P, J, 2) time-aligned keypoints of the two camera ids, p2's people matched to
    p1's under F; p2_swapped: the same matched under the exchanged roles (default p2).
    """
    t = len(p1)
    p2_swapped = p2 if p2_swapped is None else p2_swapped
    direct = sampson_distance(F, p1.reshape(-1, 2), p2.reshape(-1, 2)).reshape(t, -1)
    swapped = sampson_distance(F, p2_swapped.reshape(-1, 2), p1.reshape(-1, 2)).reshape(t, -1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        d, s = np.nanmedian(direct, axis=1), np.nanmedian(swapped, axis=1)
    return _lasting((d > tau) & (s * SWAP_RATIO < d))


def exchanged_frames(
    F_a: np.ndarray,
    F_b: np.ndarray,
    ref: np.ndarray,
    own_a: np.ndarray,
    own_b: np.ndarray,
    as_b: np.ndarray,
    as_a: np.ndarray,
    tau: float,
) -> np.ndarray:
    """(T,) True where two non-reference cameras a and b exchanged ids: a's points fit the
    reference-to-b geometry F_b far better than its own F_a, and b's fit F_a far better than F_b.

    ref: (T, P, J, 2) reference keypoints; own_a / own_b: each camera's points matched to the
    reference under its own F; as_b / as_a: a's points matched under F_b, b's under F_a.
    """
    t = len(ref)

    def fit(F: np.ndarray, q: np.ndarray) -> np.ndarray:
        d = sampson_distance(F, ref.reshape(-1, 2), q.reshape(-1, 2)).reshape(t, -1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmedian(d, axis=1)

    a_own, a_other, b_own, b_other = fit(F_a, own_a), fit(F_b, as_b), fit(F_b, own_b), fit(F_a, as_a)
    return _lasting((a_own > tau) & (a_other * SWAP_RATIO < a_own) & (b_own > tau) & (b_other * SWAP_RATIO < b_own))


def _lasting(flag: np.ndarray) -> np.ndarray:
    """Keep the runs of `flag` at least SWAP_FRAMES long (one odd frame is not a swap)."""
    out = np.zeros(len(flag), bool)
    for start, stop in runs(flag):
        if stop - start >= SWAP_FRAMES:
            out[start:stop] = True
    return out
