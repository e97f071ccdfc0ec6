"""Range of motion of one exercise: how far each arm's θ2, θ3 and θ4 travelled, in degrees.

Robust on purpose, because it is read as a person's progress: frames whose angles are not finite
(untracked, or a side the estimator lost) are ignored, the bounds are the 5th and 95th percentiles
(one glitched frame does not make a range), and an angle seen in fewer than MIN_FRAMES frames has
no range at all. θ2 swings the arm forward, θ3 raises it sideways, θ4 bends the elbow (SPEC §3; the
right arm's θ3, θ4 are negative). θ1, the turn of the upper arm about its own axis, is left out: it
shows only when the elbow is bent.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from server.estimation.keypoints import SIDES

ANGLES = {"theta2": 1, "theta3": 2, "theta4": 3}  # name -> column of a (2, 4) angle frame
PERCENTILES = (5.0, 95.0)
MIN_FRAMES = 10


def range_of_motion(frames: Iterable[np.ndarray]) -> dict[str, dict[str, list[float] | None]] | None:
    """{"left": {"theta2": [lo, hi], ...}, "right": {...}} in degrees from (2, 4) radian frames;
    an angle with too few finite frames is None, and None when no angle has a range."""
    rows = [np.asarray(f, dtype=float) for f in frames]
    rows = [f for f in rows if f.shape == (len(SIDES), 4)]
    if len(rows) < MIN_FRAMES:
        return None
    stacked = np.degrees(np.stack(rows))
    out: dict[str, dict[str, list[float] | None]] = {}
    for s, side in enumerate(SIDES):
        out[side] = {}
        for name, column in ANGLES.items():
            values = stacked[:, s, column]
            values = values[np.isfinite(values)]
            if len(values) < MIN_FRAMES:
                out[side][name] = None
                continue
            lo, hi = np.percentile(values, PERCENTILES)
            out[side][name] = [round(float(lo), 2), round(float(hi), 2)]
    if all(v is None for side in out.values() for v in side.values()):
        return None
    return out
