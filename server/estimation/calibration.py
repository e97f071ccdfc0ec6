"""T-pose body calibration: per-person limb lengths and shoulder width (SPEC §2, thesis §3.5).

A frame counts towards the calibration only if it looks like a T-pose: all six arm joints visible,
both arms nearly straight and nearly horizontal. The lengths are medians over the accepted frames,
after dropping frames more than 3 scaled MADs from the median, so a few bad frames do not move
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


def tpose_measurements(kp: Keypoints2D) -> tuple[np.ndarray | None, str | None]:
    """[l1_left, l1_right, l2_left, l2_right, shoulder width] of one frame, or why it is no T-pose."""
    arm, visible = kp.arm()  # (2, 3, 2), (2, 3)
    if not visible.all():
        return None, "arm_joints_missing"
    upper = np.linalg.norm(arm[:, 1] - arm[:, 0], axis=-1)
    fore = np.linalg.norm(arm[:, 2] - arm[:, 1], axis=-1)
    if (upper < MIN_ARM_PX).any() or (fore < MIN_ARM_PX).any():
        return None, "zero_length_arm"
    reach = arm[:, 2] - arm[:, 0]
    if (np.linalg.norm(reach, axis=-1) < STRAIGHTNESS * (upper + fore)).any():
        return None, "arms_not_straight"
    tilt = np.arctan2(np.abs(reach[:, 1]), np.abs(reach[:, 0]))
    outwards = reach[0, 0] > 0 > reach[1, 0]  # left arm towards image right, right arm left
    if (tilt > MAX_TILT).any() or not outwards:
        return None, "not_a_tpose"
    width = float(np.linalg.norm(arm[0, 0] - arm[1, 0]))
    return np.array([upper[0], upper[1], fore[0], fore[1], width]), None


class TPoseCalibrator:
    """Collects T-pose frames until `frames_needed` are accepted, then gives the calibration."""

    def __init__(self, frames_needed: int = 30):
        self.frames_needed = frames_needed
        self.samples: list[np.ndarray] = []
        self.last_problem: str | None = None

    @property
    def progress(self) -> float:
        return min(1.0, len(self.samples) / self.frames_needed)

    def push(self, kp: Keypoints2D) -> BodyCalibration | None:
        sample, problem = tpose_measurements(kp)
        self.last_problem = problem
        if sample is not None:
            self.samples.append(sample)
        return self.result() if len(self.samples) >= self.frames_needed else None

    def result(self) -> BodyCalibration:
        if not self.samples:
            raise CalibrationError(self.last_problem or "no_tpose", "no T-pose frame was seen")
        return robust_calibration(np.array(self.samples))


def robust_calibration(samples: np.ndarray) -> BodyCalibration:
    """Median lengths of (N, 5) measurements after a 3-MAD outlier cut per frame."""
    med = np.median(samples, axis=0)
    mad = 1.4826 * np.median(np.abs(samples - med), axis=0) + 1e-9
    keep = (np.abs(samples - med) <= 3 * mad + 0.02 * med).all(axis=1)
    good = samples[keep] if keep.sum() >= max(3, len(samples) // 3) else samples
    m = np.median(good, axis=0)
    if (m[:4] < MIN_ARM_PX).any():
        raise CalibrationError("zero_length_arm", "an arm has (almost) zero length")
    return BodyCalibration(upper_arm=m[0:2], forearm=m[2:4], shoulder_width=float(m[4]), frames=len(good))
