"""Limb lengths and shoulder width from the stream itself, in the camera's pixels, from frame one.

Without a T-pose the estimator still needs lengths in pixels. The trunk of a person facing the
camera is seen nearly at full size, so the shoulder width and the torso (shoulder midpoint to hip
midpoint), each divided by its length in the person's `BodyMeasures` (a stored measurement, the
height, or the population's proportions), give the person's scale in pixels per metre; the scale
in use is the mean of the two cues' medians over a sliding window (a person who walks towards the
camera changes it; a bad frame does not). Each limb is then the larger of its proportion's length
at that scale and a high percentile of its own projected length over the window (both arms
pooled: limbs are symmetric), since a limb seen in the image plane shows its full length; capped
at `MAX_STRETCH` times the proportion's length, so that outlier keypoints and the perspective
enlargement of a forearm swung towards the camera cannot inflate it much. Overestimated limbs are
the worse error (the fit explains the surplus by pointing the limb at the camera).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from server.estimation.body_measures import BodyMeasures
from server.estimation.calibration import MIN_ARM_PX, BodyCalibration
from server.estimation.keypoints import JOINT, Keypoints2D

TORSO_PER_SHOULDER_WIDTH = 0.288 / 0.259  # shoulder to hip joint (Drillis & Contini) over shoulder width
WINDOW = 300  # frames (10 s at 30 fps)
LIMB_PERCENTILE = 60.0  # of a limb's projected length: the arm is seen near full length often enough
MAX_STRETCH = 1.15  # a limb is at most this times its proportion's length
REFRESH = 10  # frames between two recomputations of the lengths (they change slowly)


class StreamBody:
    """Pushes one person's keypoints; `calibration` is the lengths in pixels (None before any
    segment was seen), `source` the `BodyMeasures` source behind them, or "stream" when they
    come from the population's proportions and the stream alone."""

    def __init__(self, measures: BodyMeasures | None = None, window: int = WINDOW):
        self.measures = measures or BodyMeasures.proportions()
        m = self.measures
        # Reference lengths (metres) of [shoulder width, torso, upper arm x2, forearm x2].
        self.reference = np.array([m.shoulder_width, TORSO_PER_SHOULDER_WIDTH * m.shoulder_width,
                                   m.upper_arm, m.upper_arm, m.forearm, m.forearm])  # fmt: skip
        self.samples: deque[np.ndarray] = deque(maxlen=window)
        self.calibration: BodyCalibration | None = None
        self.observed = False  # both limbs were seen at (nearly) the length in use, not only the prior
        self._since = REFRESH

    @property
    def source(self) -> str:
        return "stream" if self.measures.source == "proportions" else self.measures.source

    def reset(self) -> None:
        self.samples.clear()
        self.calibration = None
        self.observed = False
        self._since = REFRESH

    def push(self, kp: Keypoints2D) -> BodyCalibration | None:
        sample = segment_lengths(kp)
        if np.isfinite(sample).any():
            self.samples.append(sample)
            self._since += 1
            if self._since >= REFRESH or self.calibration is None:
                self._since = 0
                self.calibration = self._estimate()
        return self.calibration

    def _estimate(self) -> BodyCalibration | None:
        s = np.array(self.samples)  # (N, 6) pixels, NaN = not seen
        cues = [np.median(c[np.isfinite(c)]) / ref for c, ref in zip(s.T, self.reference, strict=True)
                if np.isfinite(c).any()]  # fmt: skip
        if not cues:
            return None
        # the trunk's cues when there are any, else the limbs' (a lower bound: they foreshorten)
        trunk = [np.median(c[np.isfinite(c)]) / ref for c, ref in zip(s.T[:2], self.reference[:2], strict=True)
                 if np.isfinite(c).any()]  # fmt: skip
        scale = float(np.mean(trunk)) if trunk else float(max(cues))
        m = self.measures
        upper, seen_upper = _limb(s[:, 2:4], m.upper_arm * scale)
        fore, seen_fore = _limb(s[:, 4:6], m.forearm * scale)
        self.observed = seen_upper and seen_fore
        if min(upper, fore) < MIN_ARM_PX:
            return None
        widths = s[:, 0][np.isfinite(s[:, 0])]
        width = float(np.median(widths)) if len(widths) else m.shoulder_width * scale
        return BodyCalibration(upper_arm=np.array([upper, upper]), forearm=np.array([fore, fore]),
                               shoulder_width=width, frames=len(s))  # fmt: skip


def _limb(seen: np.ndarray, prior: float) -> tuple[float, bool]:
    """The limb's length and whether its own projections confirm it (seen at >= 90 % of it)."""
    values = seen[np.isfinite(seen)]
    observed = float(np.percentile(values, LIMB_PERCENTILE)) if len(values) else 0.0
    length = min(max(prior, observed), MAX_STRETCH * prior)
    return length, observed >= 0.9 * length


_L, _R = JOINT["left_shoulder"], JOINT["right_shoulder"]


def segment_lengths(kp: Keypoints2D) -> np.ndarray:
    """[shoulder width, torso, upper arm L, R, forearm L, R] in pixels of one frame, NaN where a
    segment's ends are not both visible. The torso is shoulder midpoint to hip midpoint."""
    xy = kp.xy
    hips = 0.5 * (xy[JOINT["left_hip"]] + xy[JOINT["right_hip"]])
    shoulders = 0.5 * (xy[_L] + xy[_R])
    pairs = ((xy[_L], xy[_R]), (shoulders, hips), (xy[5], xy[7]), (xy[6], xy[8]), (xy[7], xy[9]), (xy[8], xy[10]))
    return np.array([np.hypot(*(a - b)) for a, b in pairs])
