"""One person seen by a depth camera: frame → foreground → GNG-U nodes → PSO skeleton → arm angles.

The output angles are the keypoint path's (θ1..θ4 per arm, radians, kinematics.py's convention),
so rooms, results and the dashboard take them unchanged. Every frame gets a status; a frame that
cannot be used says why and changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.estimation.depth.body import BodyShape, arm_angles, joints
from server.estimation.depth.foreground import Foreground
from server.estimation.depth.frames import DepthFrame, frame_problem, point_cloud
from server.estimation.depth.gng import GNGU, GNGConfig
from server.estimation.depth.skeleton import SkeletonConfig, SkeletonFitter

MIN_POINTS = 400  # fewer foreground points than this is no person (a 320x240 person has thousands)
TPOSE_SPAN = 0.8  # arm span / height of a cloud that holds a T-pose
TPOSE_FRAMES = 6  # frames of a held T-pose before the lengths are fitted (the network settles)
CALIBRATION_POINTS = 300  # raw foreground points the T-pose length fit sees


def calibration_points(points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A sample of the T-pose frame's own points for the length fit. GNG nodes are the centroids
    of their regions, so they stop short of the hands: fitted to the nodes, the arms came out 12 %
    short (bench/depth_skeleton.py, 2026-12-20); the raw surface reaches the ends."""
    return points[rng.choice(len(points), min(CALIBRATION_POINTS, len(points)), replace=False)]


@dataclass(frozen=True)
class DepthEstimate:
    status: str  # tracking, calibrating, learning_background, no_person, or a frame_problem code
    angles: np.ndarray | None = None  # (2, 4) arms
    joints: np.ndarray | None = None  # (16, 3) camera coordinates, metres (body.JOINTS)
    nodes: int = 0


def holds_tpose(points: np.ndarray) -> bool:
    """Arms out: the upper third of the cloud is about as wide as the cloud is tall."""
    top, bottom = np.percentile(points[:, 1], [1, 99])
    height = bottom - top
    upper = points[points[:, 1] < top + 0.35 * height]
    if height <= 0 or len(upper) < 50:
        return False
    left, right = np.percentile(upper[:, 0], [1, 99])
    return (right - left) >= TPOSE_SPAN * height


class DepthPersonPipeline:
    def __init__(
        self,
        gng: GNGConfig | None = None,
        skeleton: SkeletonConfig | None = None,
        shape: BodyShape | None = None,
        seed: int = 0,
        foreground: Foreground | None = None,
    ):
        self.foreground = foreground or Foreground()
        self.gng = GNGU(gng or GNGConfig(), seed=seed)
        self.fitter = SkeletonFitter(shape, skeleton or SkeletonConfig(), seed=seed + 1)
        self.calibrated = shape is not None
        self._held = 0
        self._rng = np.random.default_rng(seed + 2)

    def push(self, frame: DepthFrame) -> DepthEstimate:
        problem = frame_problem(frame)
        if problem is not None:
            return DepthEstimate(problem)
        background = self.foreground.background
        if background is not None and background.shape != frame.depth_mm.shape:
            return DepthEstimate("wrong_size")  # the camera came back at another resolution
        mask = self.foreground.mask(frame.depth_mm)
        if mask is None:
            return DepthEstimate("learning_background")
        points = point_cloud(frame.depth_mm, frame.intrinsics, mask)
        if len(points) < MIN_POINTS:
            self.gng.reset()
            return DepthEstimate("no_person")
        self.gng.fit(points)
        nodes, weights, _ = self.gng.nodes()
        if not self.calibrated:
            self._held = self._held + 1 if holds_tpose(points) else 0
            if self._held < TPOSE_FRAMES:
                return DepthEstimate("calibrating", nodes=len(nodes))
            sample = calibration_points(points, self._rng)
            self.fitter.calibrate(sample, np.ones(len(sample)))
            self.calibrated = True
        q, root = self.fitter.fit(nodes, weights)
        return DepthEstimate("tracking", arm_angles(q), joints(self.fitter.shape, q, root), len(nodes))
