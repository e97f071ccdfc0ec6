"""Correspondences across phones: per-camera tracks, clock alignment, resampling, association.

Phones have their own clocks and shutters, so a joint seen by camera 1 at t has no frame of
camera 2 at exactly t. The clock offset is found by cross-correlating how fast the arms move in
each view (speed is nearly view-independent in timing), then camera 2's keypoints are linearly
interpolated to camera 1's timestamps. People are matched across views by epipolar distance
(Hungarian assignment) once F is known; before that only the subject is matched, by which of
the other camera's people fits one epipolar geometry with them (`estimate._self_calibrate`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from server.estimation.keypoints import ARM_JOINTS, NUM_JOINTS
from server.protocol.stream import FrameLine, Stream, keypoint_array, keypoint_problem

from .fundamental import sampson_distance

MIN_CONFIDENCE = 0.3


@dataclass
class CameraTrack:
    """One camera's frames: times (N,), frame numbers (N,), keypoints (N, P, 17, 2) NaN-masked.

    People are indexed by their stream id when the phone sends ids, else by order in the frame.
    """

    camera: str
    times: np.ndarray
    frames: np.ndarray
    keypoints: np.ndarray

    @property
    def people(self) -> int:
        return self.keypoints.shape[1]


def camera_tracks(stream: Stream, min_confidence: float = MIN_CONFIDENCE) -> dict[str, CameraTrack]:
    """Tracks of every camera that sent frames, in header order, each sorted by time."""
    by_camera: dict[str, list[FrameLine]] = {c.id: [] for c in stream.header.cameras}
    for frame in stream.frames:
        by_camera[frame.camera].append(frame)
    tracks = {}
    for cam, frames in by_camera.items():
        if not frames:
            continue
        frames.sort(key=lambda f: f.t)
        slots: dict[int, int] = {}
        for f in frames:
            for i, person in enumerate(f.people):
                slots.setdefault(person.id if person.id is not None else i, len(slots))
        kp = np.full((len(frames), max(len(slots), 1), NUM_JOINTS, 2), np.nan)
        for n, f in enumerate(frames):
            for i, person in enumerate(f.people):
                if keypoint_problem(person) is not None:
                    continue
                arr = keypoint_array(person)
                good = np.isfinite(arr).all(-1) & (arr[:, 2] >= min_confidence)
                kp[n, slots[person.id if person.id is not None else i]] = np.where(good[:, None], arr[:, :2], np.nan)
        tracks[cam] = CameraTrack(cam, np.array([f.t for f in frames]), np.array([f.frame for f in frames]), kp)
    return tracks


def temporal_median(tracks: np.ndarray, window: int = 5) -> np.ndarray:
    """Running median over `window` frames of (T, ...) tracks, NaN ignored: removes one-frame
    detector outliers before tracks are differenced."""
    half = window // 2
    padded = np.concatenate([np.repeat(tracks[:1], half, 0), tracks, np.repeat(tracks[-1:], half, 0)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(np.lib.stride_tricks.sliding_window_view(padded, window, axis=0), axis=-1)


def arm_motion(track: CameraTrack, step: float, span: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """(times, (G, 4) vertical velocity of both elbows and wrists) on a uniform `step` grid, px/s.

    Vertical, because phones stand upright and differ by a turn about the vertical: a joint's
    image y-velocity has the same sign and timing in both views, where x-velocities and speeds
    differ with the viewpoint. The tracks are median-filtered (one-frame outliers), interpolated
    onto the grid (dropped frames and jittery stamps cannot bias it), differenced over ~`span`
    seconds (pixel noise) and the median taken over people.
    """
    if len(track.times) < 2:
        return np.zeros(0), np.zeros((0, 4))
    grid = np.arange(track.times[0], track.times[-1] + 1e-9, step)
    k = max(1, int(round(span / step / 2)))
    if len(grid) <= 2 * k:
        return np.zeros(0), np.zeros((0, 4))
    period = float(np.median(np.diff(track.times)))
    smooth = CameraTrack(track.camera, track.times, track.frames, temporal_median(track.keypoints))
    y = resample(smooth, grid, max_gap=2.5 * period)[:, :, ARM_JOINTS[:, 1:].ravel(), 1]  # (G, P, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        velocity = np.nanmedian((y[2 * k :] - y[: -2 * k]) / (2 * k * step), axis=1)
    return grid[k:-k], velocity


def _standardise(x: np.ndarray) -> np.ndarray:
    """Per-channel z-score clipped to ±4: one jump (a glitch, a cut) must not dominate."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        z = (x - np.nanmean(x, axis=0)) / np.maximum(np.nanstd(x, axis=0), 1e-12)
    return np.clip(z, -4.0, 4.0)


def estimate_offset(
    a: CameraTrack, b: CameraTrack, max_offset: float = 0.25, step: float = 0.005
) -> tuple[float, float]:
    """(δ, correlation): an event at time t on a's clock is at t + δ on b's clock.

    The Pearson correlation of the two cameras' vertical arm velocities (`arm_motion`, one
    channel per joint, averaged over channels) over candidate offsets on a `step` grid, refined
    by a parabola through the peak. A correlation below ~0.5 means the arms did not move enough
    (or the views disagree) for the offset to be trusted. Repetitive motion (waving) is
    ambiguous by its period, so the search spans only `max_offset` around the stamped times:
    phones stamp frames with the server-synchronised clock, which is good to ~0.1 s.
    """
    if len(a.times) < 2 or len(b.times) < 2:
        return 0.0, 0.0
    grid_step = float(min(np.median(np.diff(a.times)), np.median(np.diff(b.times))))
    (ta, va), (tb, vb) = arm_motion(a, grid_step), arm_motion(b, grid_step)
    if len(ta) < 10 or len(tb) < 10:
        return 0.0, 0.0
    va, vb = _standardise(va), _standardise(vb)
    offsets = np.arange(-max_offset, max_offset + step / 2, step)
    corr = np.zeros(len(offsets))
    weight = np.zeros(len(offsets))
    for c in range(va.shape[1]):
        kb = np.isfinite(vb[:, c])
        if kb.sum() < 10:
            continue
        y = np.interp(ta[None, :] + offsets[:, None], tb[kb], vb[kb, c], left=np.nan, right=np.nan)
        x = np.where(np.isfinite(y), va[None, :, c], np.nan)
        y = np.where(np.isfinite(x), y, np.nan)
        n = np.isfinite(x).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            xc = x - np.nanmean(x, axis=1, keepdims=True)
            yc = y - np.nanmean(y, axis=1, keepdims=True)
            r = np.nansum(xc * yc, 1) / np.sqrt(np.nansum(xc**2, 1) * np.nansum(yc**2, 1))
        good = np.isfinite(r) & (n >= max(10, (2 * len(ta)) // 3))
        corr += np.where(good, r * n, 0.0)
        weight += np.where(good, n, 0.0)
    if not (weight > 0).any():
        return 0.0, 0.0
    corr = np.where(weight > 0, corr / np.maximum(weight, 1), -np.inf)
    i = int(np.argmax(corr))
    delta = offsets[i]
    if 0 < i < len(offsets) - 1 and np.isfinite(corr[i - 1]) and np.isfinite(corr[i + 1]):
        c0, c1, c2 = corr[i - 1], corr[i], corr[i + 1]
        denom = c0 - 2 * c1 + c2
        if denom < 0:
            delta += step * 0.5 * (c0 - c2) / denom
    return float(delta), float(corr[i])


def resample(track: CameraTrack, times: np.ndarray, max_gap: float) -> np.ndarray:
    """Keypoints (len(times), P, 17, 2) linearly interpolated at `times` (on the track's clock);
    NaN where the bracketing frames are more than `max_gap` s apart, outside the track, or
    where either bracketing point is missing."""
    t = track.times
    j = np.clip(np.searchsorted(t, times, side="right"), 1, max(len(t) - 1, 1))
    i = j - 1
    if len(t) == 1:
        out = np.broadcast_to(track.keypoints[0], (len(times),) + track.keypoints.shape[1:]).copy()
        out[np.abs(times - t[0]) > max_gap / 2] = np.nan
        return out
    span = t[j] - t[i]
    w = np.clip((times - t[i]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
    out = (1 - w)[:, None, None, None] * track.keypoints[i] + w[:, None, None, None] * track.keypoints[j]
    # Exactly on a frame: the neighbour does not matter (its NaN must not mask the point).
    exact_i, exact_j = np.isclose(times, t[i]), np.isclose(times, t[j])
    out[exact_i] = track.keypoints[i[exact_i]]
    out[exact_j] = track.keypoints[j[exact_j]]
    bad = (span > max_gap) & ~exact_i & ~exact_j
    bad |= (times < t[0] - 1e-9) | (times > t[-1] + 1e-9)
    out[bad] = np.nan
    return out


def associate(F: np.ndarray, people1: np.ndarray, people2: np.ndarray, gate: float) -> np.ndarray:
    """(T, P1) index of each view-1 person's partner in view 2, or -1.

    people1 (T, P1, 17, 2), people2 (T, P2, 17, 2). The cost of a pair is the median Sampson
    distance over joints seen in both; pairs costlier than `gate` px are not matched.
    """
    t, n1, n2 = people1.shape[0], people1.shape[1], people2.shape[1]
    a = np.broadcast_to(people1[:, :, None], (t, n1, n2, NUM_JOINTS, 2)).reshape(-1, 2)
    b = np.broadcast_to(people2[:, None], (t, n1, n2, NUM_JOINTS, 2)).reshape(-1, 2)
    d = sampson_distance(F, a, b).reshape(t, n1, n2, NUM_JOINTS)
    seen = np.isfinite(d).sum(-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        cost = np.where(seen >= 3, np.nanmedian(d, axis=-1), np.inf)
    match = np.full((t, n1), -1)
    for k in range(t):
        c = np.where(np.isfinite(cost[k]), cost[k], 1e9)
        rows, cols = linear_sum_assignment(c)
        keep = cost[k, rows, cols] < gate
        match[k, rows[keep]] = cols[keep]
    return match


def gather(people2: np.ndarray, match: np.ndarray) -> np.ndarray:
    """View-2 keypoints reordered to view 1's people (T, P1, 17, 2); NaN where unmatched."""
    t = np.arange(len(match))[:, None]
    out = people2[t, np.maximum(match, 0)]
    out[match < 0] = np.nan
    return out
