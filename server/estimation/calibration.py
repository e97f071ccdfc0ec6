"""T-pose body calibration: per-person limb lengths and shoulder width (SPEC §2, thesis §3.5).

An arm's frame counts towards the calibration only if it looks like half a T-pose: its three joints
visible, the arm nearly straight, nearly horizontal and pointing outwards; the shoulder width counts
when both shoulders are seen with such an arm. The lengths are medians over the accepted frames,
after dropping values more than 3 scaled MADs from the median, so a few bad frames do not move
them. Units are those of the keypoints (pixels for a monocular view).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.estimation.keypoints import Keypoints2D

STRAIGHTNESS = 0.92  # |shoulder-wrist| / (|shoulder-elbow| + |elbow-wrist|) of a straight arm
MAX_TILT = np.deg2rad(25.0)  # how far from horizontal an arm may point in a T-pose
MIN_ARM_PX = 5.0  # shorter limbs are a detection failure, not a person


class CalibrationError(ValueError):
    """A calibration that cannot succeed; `code` is stable for clients."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class BodyCalibration:
    upper_arm: np.ndarray  # (2,) per side [left, right]
    forearm: np.ndarray  # (2,)
    shoulder_width: float
    frames: int

    @property
    def arm_length(self) -> np.ndarray:
        return self.upper_arm + self.forearm


def tpose_measurements(kp: Keypoints2D) -> tuple[np.ndarray, str | None]:
    """[l1_left, l1_right, l2_left, l2_right, shoulder width] of one frame, NaN where that part
    is not a usable T-pose, and the first problem seen (None when everything was measured).

    Each arm counts on its own, so that a dropped wrist spoils one arm's frame, not both.
    """
    arm, visible = kp.arm()  # (2, 3, 2), (2, 3)
    out = np.full(5, np.nan)
    problem = None
    for s in range(2):
        upper = float(np.linalg.norm(arm[s, 1] - arm[s, 0]))
        fore = float(np.linalg.norm(arm[s, 2] - arm[s, 1]))
        reach = arm[s, 2] - arm[s, 0]
        outwards = reach[0] > 0 if s == 0 else reach[0] < 0  # left arm towards image right
        if not visible[s].all():
            problem = problem or "arm_joints_missing"
        elif upper < MIN_ARM_PX or fore < MIN_ARM_PX:
            problem = problem or "zero_length_arm"
        elif np.linalg.norm(reach) < STRAIGHTNESS * (upper + fore):
            problem = problem or "arms_not_straight"
        elif np.arctan2(abs(reach[1]), abs(reach[0])) > MAX_TILT or not outwards:
            problem = problem or "not_a_tpose"
        else:
            out[s], out[2 + s] = upper, fore
    if visible[:, 0].all() and np.isfinite(out[:4]).any():
        out[4] = float(np.linalg.norm(arm[0, 0] - arm[1, 0]))
    return out, problem


class TPoseCalibrator:
    """Collects T-pose frames until every measurement has `frames_needed` samples."""

    def __init__(self, frames_needed: int = 30):
        self.frames_needed = frames_needed
        self.samples: list[np.ndarray] = []
        self.last_problem: str | None = None

    def _counts(self) -> np.ndarray:
        return np.isfinite(np.array(self.samples)).sum(axis=0) if self.samples else np.zeros(5)

    @property
    def progress(self) -> float:
        return float(min(1.0, self._counts().min() / self.frames_needed))

    def push(self, kp: Keypoints2D) -> BodyCalibration | None:
        sample, self.last_problem = tpose_measurements(kp)
        if np.isfinite(sample).any():
            self.samples.append(sample)
        return self.result() if self._counts().min() >= self.frames_needed else None

    def result(self) -> BodyCalibration:
        if self._counts().min() == 0:
            raise CalibrationError(self.last_problem or "no_tpose", "no usable T-pose was seen")
        return robust_calibration(np.array(self.samples))


def robust_calibration(samples: np.ndarray) -> BodyCalibration:
    """Median of each measurement (columns of (N, 5), NaN = not measured in that frame) after a
    3-MAD outlier cut."""
    values = []
    used = []
    for col in samples.T:
        col = col[np.isfinite(col)]
        med = np.median(col)
        mad = 1.4826 * np.median(np.abs(col - med)) + 1e-9
        keep = np.abs(col - med) <= 3 * mad + 0.02 * med
        good = col[keep] if keep.sum() >= max(3, len(col) // 3) else col
        values.append(float(np.median(good)))
        used.append(len(good))
    m = np.array(values)
    if (m[:4] < MIN_ARM_PX).any():
        raise CalibrationError("zero_length_arm", "an arm has (almost) zero length")
    return BodyCalibration(upper_arm=m[0:2], forearm=m[2:4], shoulder_width=float(m[4]), frames=min(used))
