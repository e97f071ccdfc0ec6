"""Two-view geometry: one camera pair in camera 1's frame, triangulation and metric scale.

Self-calibration (ESSAC) gives R and a unit t: the reconstruction is right up to one scale, which
the person's calibrated limb lengths fix. A calibration file gives metric R, t directly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .essac import EssacResult
from .rig import Camera, intrinsics
from .triangulation import bone_lengths, triangulate

# Upper arm and forearm, left then right, as (joint, joint) pairs of COCO-17.
ARM_BONES = np.array([[5, 7], [6, 8], [7, 9], [8, 10]])


@dataclass(frozen=True)
class TwoViewGeometry:
    """Camera 1 at the origin; camera 2 maps x2 = R x1 + t. `metric` when t is in metres."""

    K1: np.ndarray
    K2: np.ndarray
    R: np.ndarray
    t: np.ndarray
    metric: bool = False

    @property
    def P1(self) -> np.ndarray:
        return self.K1 @ np.eye(3, 4)

    @property
    def P2(self) -> np.ndarray:
        return self.K2 @ np.hstack([self.R, self.t[:, None]])

    @classmethod
    def from_essac(cls, result: EssacResult, size1: tuple[int, int], size2: tuple[int, int]) -> TwoViewGeometry:
        if result.f1 is None or result.f2 is None or result.R is None or result.t is None:
            raise ValueError("ESSAC ran without principal points: no focal lengths, no pose")
        return cls(intrinsics(result.f1, *size1), intrinsics(result.f2, *size2), result.R, result.t)

    @classmethod
    def from_cameras(cls, cam1: Camera, cam2: Camera) -> TwoViewGeometry:
        R = cam2.R @ cam1.R.T
        return cls(cam1.K, cam2.K, R, cam2.t - R @ cam1.t, metric=True)

    def scaled(self, factor: float) -> TwoViewGeometry:
        return replace(self, t=self.t * factor, metric=True)

    def triangulate(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """(..., 3) points in camera 1's frame from (..., 2) pixels."""
        return triangulate(self.P1, self.P2, x1, x2)


def limb_scale(points: np.ndarray, lengths: np.ndarray, bones: np.ndarray = ARM_BONES) -> float:
    """Factor that turns an up-to-scale reconstruction (..., J, 3) metric: the median ratio of
    calibrated bone lengths (B,) to the triangulated ones (medians resist bad joints)."""
    measured = bone_lengths(points, bones).reshape(-1, len(bones))
    ratio = np.asarray(lengths, float)[None, :] / measured
    ratio = ratio[np.isfinite(ratio) & (ratio > 0)]
    if not len(ratio):
        raise ValueError("no bone was triangulated in both views: cannot fix the scale")
    return float(np.median(ratio))
