"""Two-view 3D: the rig's geometry in camera 1's frame, triangulation, metric scale, and the
two-view observation the SSGA refines the arm angles against.

Self-calibration (ESSAC) gives R and a unit t: the reconstruction is right up to one scale, which
the person's calibrated limb lengths fix. A calibration file gives metric R, t directly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from server.estimation.arm_kernels import PERSPECTIVE
from server.estimation.arm_observation import ArmObservation
from server.estimation.keypoints import ARM_JOINTS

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
        if result.f1 is None or result.R is None or result.t is None:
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


def arm_observation(
    geometry: TwoViewGeometry,
    q1: np.ndarray,
    q2: np.ndarray,
    shoulders: np.ndarray,
    lengths: np.ndarray,
) -> ArmObservation:
    """An ArmObservation with V = 2 perspective views for N people.

    q1, q2: (N, 17, 2) corrected pixels (NaN = masked); shoulders: (N, 2, 3) triangulated
    shoulders in camera 1's frame (the person frame is camera 1's axes, as in the monocular
    case); lengths: (N, 2 sides, 2) [l1, l2] in the geometry's units. Lanes: 2 * person + side.
    """
    n = len(q1)
    b = 2 * n
    views = (q1, q2)
    target = np.stack([v[:, ARM_JOINTS[:, 1:], :] for v in views], axis=1)  # (N, V, 2, 2, 2)
    target = target.transpose(0, 2, 1, 3, 4).reshape(b, 2, 2, 2)
    weight = np.isfinite(target).all(-1).astype(float)
    target = np.nan_to_num(target)
    sh = shoulders.reshape(b, 3)
    rot = np.empty((b, 2, 3, 3))
    rot[:, 0], rot[:, 1] = np.eye(3), geometry.R
    trans = np.stack([sh, sh @ geometry.R.T + geometry.t], axis=1)
    intr = np.array([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]] for K in (geometry.K1, geometry.K2)])
    return ArmObservation(
        target=target,
        weight=weight,
        lengths=np.asarray(lengths, float).reshape(b, 2),
        side=np.tile([0, 1], n),
        rot=rot,
        trans=trans,
        anchor=np.zeros((b, 2, 2)),
        intrinsics=np.broadcast_to(intr, (b, 2, 4)).copy(),
        mode=np.array([PERSPECTIVE, PERSPECTIVE]),
    )
