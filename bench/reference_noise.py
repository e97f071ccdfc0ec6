"""How far the four-camera reference of bench/real_monocular.py is itself from the truth: the
floor under any one-camera figure scored against it (issue 15's flexion <= 10 deg, elevation <= 6 deg).

The reference is triangulated from Taiso's own detections, so it has noise of its own. Two
estimates of it, in the angles the issue scores (elbow flexion, upper-arm elevation from the
trunk's downward axis):
- jitter: each angle's residual from a local quadratic over 9 frames (150 ms at 60 fps; arms move
  smoothly on that scale), turned into the noise's standard deviation (white noise of sigma leaves
  sigma * sqrt(1 - h) at the centre, h the fit's leverage there) and the MAE noise alone would cost
  (sigma * sqrt(2 / pi));
- leave one camera out: the same reference built from the three other cameras, against the
  four-camera one, on the frames where both exist (three cameras are noisier: an upper bound).
Then what the noise does to the scores: `taiso estimate` and the flat lift of each camera scored
against the reference as it is and low-passed the way Pose2Sim filters its triangulations by
default (Butterworth, 4th order, 6 Hz, zero-lag; runs of >= 16 known frames, shorter ones as they are).

Usage: [TAISO_SHARED_DATA=.../shared/data] .venv/bin/python bench/reference_noise.py
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.signal import butter, filtfilt

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from common import table
from detector_real import CAMERAS, MULTI, calibration, read
from real_monocular import ARM, detect, estimate, identities, reference, score_camera

HALF = 4  # the local fit spans 2 * HALF + 1 frames
FPS, CUTOFF_HZ, MIN_RUN = 60.0, 6.0, 16


def arm_angles(X: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """side -> {"flexion", "elevation"} per frame (degrees, NaN where a joint is unknown)."""
    down = X[:, 11:13].mean(1) - X[:, 5:7].mean(1)
    out = {}
    for side, (s, e, w) in ARM.items():
        upper, fore = X[:, e] - X[:, s], X[:, w] - X[:, e]
        out[side] = {"flexion": _angle(upper, fore), "elevation": _angle(upper, down)}
    return out


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def jitter_residuals(series: np.ndarray) -> np.ndarray:
    """Residuals, scaled to the noise's sigma, of each frame whose 9-frame window is all known."""
    t = np.arange(-HALF, HALF + 1)
    A = np.vander(t, 3)
    centre = (A @ np.linalg.pinv(A))[HALF]  # the fit's value at the centre, as weights on the window
    scale = 1.0 / np.sqrt(1.0 - centre[HALF])
    windows = np.lib.stride_tricks.sliding_window_view(series, 2 * HALF + 1)
    ok = np.isfinite(windows).all(1)
    return (windows[ok, HALF] - windows[ok] @ centre) * scale


def low_passed(ref: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """Each joint's coordinates filtered forwards and backwards over its runs of known frames."""
    b, a = butter(4, CUTOFF_HZ / (FPS / 2))
    out = {}
    for g, X in ref.items():
        Y = X.copy()
        for j in range(X.shape[1]):
            known = np.isfinite(X[:, j]).all(-1)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], known.astype(int), [0]])))
            for start, stop in zip(edges[::2], edges[1::2], strict=True):
                if stop - start >= MIN_RUN:
                    Y[start:stop, j] = filtfilt(b, a, X[start:stop, j], axis=0, padlen=stop - start - 1)
        out[g] = Y
    return out


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    cv2.setNumThreads(1)
    cams = calibration()
    found = {c: detect(read(MULTI / "videos" / f"{c}.mp4")) for c in CAMERAS}
    ids = identities(found, cams)
    full = reference(found, ids, cams)
    angles = {g: arm_angles(X) for g, X in full.items()}

    rows, pooled = [], {"flexion": [], "elevation": []}
    for g, sides in angles.items():
        for side, metrics in sides.items():
            row = [g, side]
            for name in ("flexion", "elevation"):
                r = jitter_residuals(metrics[name])
                pooled[name].append(r)
                row += [len(r), float(r.std()) if len(r) > 1 else "n/a"]
            rows.append(row)
    line = ["all", ""]
    for name in ("flexion", "elevation"):
        r = np.concatenate(pooled[name])
        line += [len(r), float(r.std())]
    rows.append(line)
    print("jitter of the four-camera reference: noise sigma (deg) from the residual of a 9-frame local quadratic")
    print(table(rows, ["person", "arm", "flexion frames", "flexion sigma", "elevation frames", "elevation sigma"]))
    for name in ("flexion", "elevation"):
        sigma = float(np.concatenate(pooled[name]).std())
        print(f"  {name}: MAE noise alone would cost ~{sigma * np.sqrt(2 / np.pi):.1f} deg")

    rows = []
    for left_out in CAMERAS:
        three = reference(found, ids, cams, tuple(c for c in CAMERAS if c != left_out))
        diffs = {"flexion": [], "elevation": []}
        for g, X in three.items():
            for side, metrics in arm_angles(X).items():
                for name, v in metrics.items():
                    d = np.abs(v - angles[g][side][name])
                    diffs[name].append(d[np.isfinite(d)])
        row = [left_out]
        for name in ("flexion", "elevation"):
            d = np.concatenate(diffs[name])
            row += [len(d), float(d.mean()), float(np.median(d)), float(np.percentile(d, 95))]
        rows.append(row)
    print()
    print("leave one camera out: |three-camera reference - four-camera reference| (deg), same frames")
    print(table(rows, ["camera left out", "flexion n", "flexion MAE", "median", "p95",
                       "elevation n", "elevation MAE", "median", "p95"]))  # fmt: skip

    filtered = low_passed(full)
    pooled_scores: dict[tuple[str, str], collections.defaultdict] = {}
    for c in CAMERAS:
        ests = {"taiso estimate": estimate(found[c], c)[0]}
        for label, ref in (("as it is", full), ("low-passed", filtered)):
            acc = score_camera(c, found[c], ids, ref, cams, ests)[0]
            for method in ("taiso estimate", "flat lift"):
                into = pooled_scores.setdefault((label, method), collections.defaultdict(list))
                for k, v in acc[method].items():
                    into[k].extend(v)
    rows = [[label, method, len(a["flex"]), float(np.mean(a["flex"])), float(np.mean(a["elev"]))]
            for (label, method), a in pooled_scores.items()]  # fmt: skip
    print()
    print("scores against the reference as it is and low-passed (Pose2Sim's default filter)")
    print(table(rows, ["reference", "method", "arm-frames", "flexion MAE", "elevation MAE"]))


if __name__ == "__main__":
    main()
