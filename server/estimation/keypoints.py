"""COCO-17 keypoints with confidences; missing or unreliable joints are masked, never zeros."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COCO17: tuple[str, ...] = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hip", "right_hip",
    "left_knee", "right_knee", "left_ankle", "right_ankle",
)  # fmt: skip
JOINT: dict[str, int] = {name: i for i, name in enumerate(COCO17)}
NUM_JOINTS = len(COCO17)
SIDES = ("left", "right")
# (shoulder, elbow, wrist) indices per side, in SIDES order.
ARM_JOINTS = np.array([[5, 7, 9], [6, 8, 10]])
# Each joint's mirror image (left <-> right): keypoints[MIRROR] exchanges every side's labels.
MIRROR = np.array([JOINT[n.replace("left", "?").replace("right", "left").replace("?", "right")] for n in COCO17])

DEFAULT_MIN_CONFIDENCE = 0.3


@dataclass(frozen=True)
class Keypoints2D:
    """2D keypoints of any leading shape (..., 17).

    `xy` holds pixel coordinates, NaN where a joint is not usable; `visible` says which joints
    are usable (finite and at least `min_confidence`); `confidence` is kept as sent.
    """

    xy: np.ndarray
    confidence: np.ndarray
    visible: np.ndarray

    @classmethod
    def from_triples(cls, triples: np.ndarray, min_confidence: float = DEFAULT_MIN_CONFIDENCE) -> Keypoints2D:
        """Build from an array (..., 17, 3) of [x, y, confidence]; NaN/inf mask the joint."""
        arr = np.asarray(triples, dtype=np.float64)
        if arr.shape[-2:] != (NUM_JOINTS, 3):
            raise ValueError(f"expected (..., {NUM_JOINTS}, 3) keypoints, got {arr.shape}")
        xy = arr[..., :2].copy()
        conf = np.nan_to_num(arr[..., 2], nan=0.0, posinf=0.0, neginf=0.0).clip(0.0, 1.0)
        visible = np.isfinite(xy).all(axis=-1) & (conf >= min_confidence)
        xy[~visible] = np.nan
        return cls(xy=xy, confidence=conf, visible=visible)

    def arm(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joints as (..., 2 sides, 3 joints [shoulder, elbow, wrist], 2) and visibility."""
        return self.xy[..., ARM_JOINTS, :], self.visible[..., ARM_JOINTS]

    def shoulder_midpoint(self) -> np.ndarray:
        """(..., 2) midpoint of both shoulders; NaN unless both are visible."""
        return 0.5 * (self.xy[..., JOINT["left_shoulder"], :] + self.xy[..., JOINT["right_shoulder"], :])
