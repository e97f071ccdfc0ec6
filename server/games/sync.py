"""Two players' rhythm-motion synchronisation: do they move together, and with the beat?

In whack-a-mole the two players make different poses (one picks the column, one the row), so
their angles differ by design; what they share is *when* they move. We therefore compare their
motion-speed envelopes (angular speed of all eight joint angles, lightly smoothed):

- `lagged_correlation`: the peak Pearson correlation of the two envelopes over lags within ±1 s,
  and that lag (positive: the second player moves later) — lagged cross-correlation;
- `angle_dtw`: the DTW distance between the two angle trajectories per aligned frame (radians);
  small when they also make similar movements;
- `beat_locking`: per player, the phase-locking value of their movement to the beat (0: no
  relation to the beat, 1: always moving at the same phase of it).

Frames where a player was not seen are NaN and are left out pairwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from server.estimation.dtw import dtw

SMOOTH_S = 0.5
MIN_OVERLAP_S = 2.0
DTW_HZ = 10.0  # the angle DTW runs on a 10 Hz resampling (rounds last minutes)


@dataclass(frozen=True)
class SyncResult:
    correlation: float | None
    lag_s: float | None
    angle_dtw: float | None
    beat_locking: tuple[float | None, float | None]

    def as_dict(self) -> dict[str, float | None | list[float | None]]:
        return {
            "correlation": self.correlation,
            "lag_s": self.lag_s,
            "angle_dtw": self.angle_dtw,
            "beat_locking": list(self.beat_locking),
        }


def _moving_average(a: np.ndarray, width: int) -> np.ndarray:
    """NaN-aware centred moving average over the first axis of (T, D)."""
    valid = np.isfinite(a).all(1)
    kernel = np.ones(width)
    count = np.convolve(valid.astype(float), kernel, "same")
    out = np.stack([np.convolve(np.where(valid, a[:, d], 0.0), kernel, "same") for d in range(a.shape[1])], 1)
    out /= np.maximum(count, 1e-9)[:, None]
    out[~valid] = np.nan
    return out


def motion_speed(angles: np.ndarray, fps: float) -> np.ndarray:
    """Angular speed (T,) in rad/s of a trajectory (T, ...) smoothed over SMOOTH_S (estimation noise
    would otherwise dominate the slow movements); NaN where a frame is missing."""
    a = np.asarray(angles, dtype=float).reshape(len(angles), -1)
    speed = np.full(len(a), np.nan)
    if len(a) > 1:
        smooth = _moving_average(a, max(1, int(round(SMOOTH_S * fps))))
        speed[1:] = np.linalg.norm(np.diff(smooth, axis=0), axis=1) * fps
    return speed


def lagged_correlation(
    x: np.ndarray, y: np.ndarray, fps: float, max_lag_s: float = 1.0
) -> tuple[float | None, float | None]:
    """(peak correlation, its lag in seconds) of y against x; None when they barely overlap."""
    best: tuple[float, int] | None = None
    min_overlap = int(MIN_OVERLAP_S * fps)
    n = min(len(x), len(y))
    max_lag = min(int(max_lag_s * fps), n - 1)
    for lag in range(-max_lag, max_lag + 1):
        xs, ys = (x[: n - lag], y[lag:n]) if lag >= 0 else (x[-lag:n], y[: n + lag])
        ok = np.isfinite(xs) & np.isfinite(ys)
        if ok.sum() < min_overlap:
            continue
        a, b = xs[ok] - xs[ok].mean(), ys[ok] - ys[ok].mean()
        denom = math.sqrt(float((a * a).sum() * (b * b).sum()))
        if denom < 1e-12:
            continue
        r = float((a * b).sum() / denom)
        if best is None or r > best[0]:
            best = (r, lag)
    return (None, None) if best is None else (best[0], best[1] / fps)


def beat_locking(speed: np.ndarray, fps: float, bpm: float) -> float | None:
    """Phase-locking value of movement to the beat: |Σ w·e^{iφ}| / Σ w with w the speed."""
    ok = np.isfinite(speed)
    w = speed[ok]
    if w.sum() < 1e-9:
        return None
    phase = 2 * np.pi * (np.flatnonzero(ok) / fps) * bpm / 60.0
    return float(abs((w * np.exp(1j * phase)).sum()) / w.sum())


def angle_dtw(a: np.ndarray, b: np.ndarray, fps: float) -> float | None:
    step = max(1, int(round(fps / DTW_HZ)))
    a = np.asarray(a, dtype=float).reshape(len(a), -1)[::step]
    b = np.asarray(b, dtype=float).reshape(len(b), -1)[::step]
    a, b = a[np.isfinite(a).all(1)], b[np.isfinite(b).all(1)]
    if len(a) < 2 or len(b) < 2:
        return None
    return dtw(a, b) / max(len(a), len(b))


def synchronisation(a: np.ndarray, b: np.ndarray, fps: float, bpm: float, max_lag_s: float = 1.0) -> SyncResult:
    """Synchronisation of two trajectories (T, 2, 4) sampled together at fps (NaN: not seen)."""
    sa, sb = motion_speed(a, fps), motion_speed(b, fps)
    r, lag = lagged_correlation(sa, sb, fps, max_lag_s)
    return SyncResult(r, lag, angle_dtw(a, b, fps), (beat_locking(sa, fps, bpm), beat_locking(sb, fps, bpm)))
