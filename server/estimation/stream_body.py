"""Limb lengths and shoulder width from the stream itself, in the camera's pixels, from frame one.

Without a T-pose the estimator still needs lengths in pixels. The trunk of a person facing the
camera is seen nearly at full size, so the shoulder width and the torso (shoulder midpoint to hip
midpoint), each divided by its length in the person's `BodyMeasures` (a stored measurement, the
height, or the population's proportions), give the person's scale in pixels per metre in each
frame: the mean of the two cues, each a resistant line through its last `SCALE_FRAMES` frames read
at the newest (a bad frame does not move it; a person who walks towards the camera or away does,
without lag). The lengths are
kept relative to that scale (the window's statistics are of each frame's length over its own
scale), so they follow the distance instead of averaging over it, and are given in the pixels of
the latest frame. A person who stays at one distance (the window's scales within `STEADY_SPREAD`)
gets the window's scale for every frame instead: a real detector's shoulder keypoints rise with
the arms, and a per-frame scale would pass that on to the limbs. Each limb is the larger of its
proportion's length and a percentile of its own projected length over the window (both arms
pooled: limbs are symmetric), since a limb seen in the image plane shows its full length; capped
at `MAX_STRETCH` times the proportion's length, so that outlier keypoints and the perspective
enlargement of a forearm swung towards the camera cannot inflate it much. Overestimated limbs are
the worse error (the fit explains the surplus by pointing the limb at the camera).
"""

from __future__ import annotations

import math
import statistics
from collections import deque

import numpy as np

from server.estimation.body_measures import BodyMeasures
from server.estimation.calibration import MIN_ARM_PX, BodyCalibration
from server.estimation.keypoints import JOINT, Keypoints2D

TORSO_PER_SHOULDER_WIDTH = 0.288 / 0.259  # shoulder to hip joint (Drillis & Contini) over shoulder width
WINDOW = 300  # frames (10 s at 30 fps)
LIMB_PERCENTILE = 60.0  # of a limb's projected length: the arm is seen near full length often enough
MAX_STRETCH = 1.15  # a limb is at most this times its proportion's length
REFRESH = 10  # frames between two recomputations of the proportions (they change slowly)
SCALE_FRAMES = 30  # frames of the trunk's scale trend (follows a walk, not a glitch)
MIN_TREND = 10  # values a trend needs (a slope from fewer is noise)
STEADY_SPREAD = 1.1  # the window's 90th over 10th percentile scale below which the person stays put
SCALE_STEP = 0.03  # between refreshes the lengths follow the scale only when it moved more than this


class StreamBody:
    """Pushes one person's keypoints; `calibration` is the lengths in pixels of the latest frame
    (None before any segment was seen), `source` the `BodyMeasures` source behind them, or
    "stream" when they come from the population's proportions and the stream alone."""

    def __init__(self, measures: BodyMeasures | None = None, window: int = WINDOW):
        self.measures = measures or BodyMeasures.proportions()
        m = self.measures
        # Reference lengths (metres) of [shoulder width, torso, upper arm x2, forearm x2].
        self.reference = np.array([m.shoulder_width, TORSO_PER_SHOULDER_WIDTH * m.shoulder_width,
                                   m.upper_arm, m.upper_arm, m.forearm, m.forearm])  # fmt: skip
        self.window = window
        self.reset()

    @property
    def source(self) -> str:
        return "stream" if self.measures.source == "proportions" else self.measures.source

    def reset(self) -> None:
        """Forget the person seen so far (a new person, or a recalibration)."""
        self.samples: deque[np.ndarray] = deque(maxlen=self.window)  # segment lengths, pixels
        self.scales: deque[float] = deque(maxlen=self.window)  # the trunk's scale of each sample, px/m
        self.recent: deque[tuple[float, float]] = deque(maxlen=SCALE_FRAMES)  # the trunk's two cues, px/m
        self.calibration: BodyCalibration | None = None
        self.observed = False  # both limbs were seen at (nearly) the length in use, not only the prior
        self.ratios: np.ndarray | None = None  # [upper arm, forearm, shoulder width] per unit of scale
        self.scale = math.nan  # the latest trunk scale, px/m (NaN: no trunk seen yet)
        self.scale_in_use = math.nan  # the scale of `calibration`
        self.steady = False  # the window's scales vary less than STEADY_SPREAD: one scale for all
        self.window_scale = math.nan
        self.cue_ratio = 1.0  # torso cue over shoulder-width cue, to bridge frames with one of them
        self._since = REFRESH

    def push(self, kp: Keypoints2D) -> BodyCalibration | None:
        sample = segment_lengths(kp)
        if not np.isfinite(sample).any():
            return self.calibration
        self.recent.append((float(sample[0] / self.reference[0]), float(sample[1] / self.reference[1])))
        scale = self._frame_scale()
        if math.isfinite(scale):
            self.scale = scale
        self.samples.append(sample)
        self.scales.append(self.scale)
        self._since += 1
        refresh = self._since >= REFRESH or self.ratios is None
        if refresh:
            self._since = 0
            self.ratios = self._estimate()
        if refresh or abs(self.scale / self.scale_in_use - 1.0) > SCALE_STEP:
            self.scale_in_use = self.scale
            self.calibration = self._at_scale()
        return self.calibration

    def _frame_scale(self) -> float:
        """This frame's scale (px/m): each trunk cue's robust linear trend over the last
        `SCALE_FRAMES` (`_trend`, read at the newest frame: a walk is followed without lag, a
        bad frame or a shoulder keypoint that rises with the arm moves it little), the mean of
        the two (one alone is brought to the pair's level by their ratio so far)."""
        width, torso = _trend([c[0] for c in self.recent]), _trend([c[1] for c in self.recent])
        if math.isfinite(width) and math.isfinite(torso):
            return 0.5 * (width + torso)
        if math.isfinite(width):
            return 0.5 * width * (1.0 + self.cue_ratio)
        if math.isfinite(torso):
            return 0.5 * torso * (1.0 + 1.0 / self.cue_ratio)
        return math.nan

    def _estimate(self) -> np.ndarray | None:
        """[upper arm, forearm, shoulder width] per unit of the frames' scale, over the window."""
        s = np.array(self.samples)  # (N, 6) pixels, NaN = not seen
        scale = np.array(self.scales)
        both = np.isfinite(s[:, :2]).all(-1)
        if both.any():
            self.cue_ratio = float(np.median(s[both, 1] / s[both, 0])) * self.reference[0] / self.reference[1]
        if not np.isfinite(scale).any():
            # no trunk seen: the limbs' own largest cue (a lower bound: they foreshorten), fixed
            cues = [np.median(c[np.isfinite(c)]) / ref for c, ref in zip(s.T[2:], self.reference[2:], strict=True)
                    if np.isfinite(c).any()]  # fmt: skip
            if not cues:
                return None
            self.scale = float(max(cues))
            scale = np.full(len(s), self.scale)
        finite = scale[np.isfinite(scale)]
        self.steady = float(np.percentile(finite, 90) / np.percentile(finite, 10)) < STEADY_SPREAD
        if self.steady:
            # a person at one distance: the window's trunk scale for every frame (a trunk keypoint
            # that moves with the arms then moves no limb), the mean of the two cues' medians
            trunk = [np.median(c[np.isfinite(c)]) / ref for c, ref in zip(s.T[:2], self.reference[:2], strict=True)
                     if np.isfinite(c).any()]  # fmt: skip
            self.window_scale = float(np.mean(trunk)) if trunk else self.scale
            scale = np.full(len(s), self.window_scale)
        rel = s / scale[:, None]  # metres (in the measures' units) per frame, NaN where unknown
        m = self.measures
        upper, seen_upper = _limb(rel[:, 2:4], m.upper_arm)
        fore, seen_fore = _limb(rel[:, 4:6], m.forearm)
        self.observed = seen_upper and seen_fore
        widths = rel[:, 0][np.isfinite(rel[:, 0])]
        width = float(np.median(widths)) if len(widths) else m.shoulder_width
        return np.array([upper, fore, width])

    def _at_scale(self) -> BodyCalibration | None:
        """The lengths at the latest frame's scale."""
        scale = self.window_scale if self.steady else self.scale
        if self.ratios is None or not math.isfinite(scale):
            return None
        upper, fore, width = self.ratios * scale
        if min(upper, fore) < MIN_ARM_PX:
            return None
        return BodyCalibration(upper_arm=np.array([upper, upper]), forearm=np.array([fore, fore]),
                               shoulder_width=float(width), frames=len(self.samples))  # fmt: skip


def _trend(values: list[float]) -> float:
    """Tukey's resistant line through the finite values (oldest first; the slope from the medians
    of the first and last thirds), read at the last index and kept within their range; NaN when
    none. Fewer than `MIN_TREND` values: their median. Plain Python: it runs every frame on a
    few dozen numbers, where numpy's per-call overhead would dominate."""
    pts = [(i, v) for i, v in enumerate(values) if math.isfinite(v)]
    if len(pts) < MIN_TREND:
        return statistics.median(v for _, v in pts) if pts else math.nan
    third = len(pts) // 3
    left, right = pts[:third], pts[-third:]
    run = statistics.median(i for i, _ in right) - statistics.median(i for i, _ in left)
    slope = (statistics.median(v for _, v in right) - statistics.median(v for _, v in left)) / run
    level = statistics.median(v - slope * i for i, v in pts) + slope * (len(values) - 1)
    ys = [v for _, v in pts]
    return min(max(level, min(ys)), max(ys))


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
