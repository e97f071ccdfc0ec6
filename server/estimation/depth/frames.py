"""Depth frames: 16-bit depth images in millimetres with their pinhole intrinsics and time.

A frame that cannot be used says why with a stable status code instead of raising, so that a
camera that sends zeros, saturates or changes size degrades the session, never ends it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_VALID_MM = 10_000  # beyond the range of the consumer depth cameras this path is for
MIN_VALID_FRACTION = 0.02  # fewer valid pixels than this: the frame shows nothing usable


@dataclass(frozen=True)
class DepthIntrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def default(cls, width: int = 320, height: int = 240, fov_deg: float = 58.0) -> DepthIntrinsics:
        """A Kinect/Xtion-like camera (58 degrees across) at this resolution."""
        f = 0.5 * width / np.tan(np.deg2rad(fov_deg) / 2)
        return cls(width, height, f, f, (width - 1) / 2, (height - 1) / 2)

    def rays(self) -> np.ndarray:
        """(H, W, 3) viewing directions with z = 1 (x right, y down, z away from the camera)."""
        v, u = np.mgrid[0 : self.height, 0 : self.width].astype(float)
        return np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u)], axis=-1)


@dataclass(frozen=True)
class DepthFrame:
    depth_mm: np.ndarray  # (H, W) uint16, 0 = no measurement
    intrinsics: DepthIntrinsics
    t: float  # seconds on the camera's clock
    index: int = 0


def frame_problem(frame: DepthFrame) -> str | None:
    """Why a frame cannot be used (a stable code), or None."""
    d = frame.depth_mm
    k = frame.intrinsics
    if d.ndim != 2 or d.shape != (k.height, k.width):
        return "wrong_size"
    if d.dtype != np.uint16:
        return "wrong_type"
    valid = (d > 0) & (d < MAX_VALID_MM)
    if not valid.any():
        return "saturated" if (d > 0).any() else "no_depth"
    if valid.mean() < MIN_VALID_FRACTION:
        return "too_few_points"
    return None


def point_cloud(depth_mm: np.ndarray, intrinsics: DepthIntrinsics, mask: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) points in metres of the valid pixels (optionally only where mask is true)."""
    valid = (depth_mm > 0) & (depth_mm < MAX_VALID_MM)
    if mask is not None:
        valid &= mask
    v, u = np.nonzero(valid)
    z = depth_mm[v, u].astype(float) / 1000.0
    k = intrinsics
    return np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=1)
