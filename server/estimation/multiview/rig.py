"""Pinhole cameras of a multi-phone rig: intrinsics K, pose (R, t) world->camera, image size.

Used by self-calibration (principal point at the image centre, square pixels), by triangulation
and by calibration files. Conventions: x_cam = R @ X + t, pixel = K @ x_cam / z.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def intrinsics(focal: float, width: float, height: float) -> np.ndarray:
    """K with square pixels and the principal point at the image centre."""
    return np.array([[focal, 0.0, width / 2.0], [0.0, focal, height / 2.0], [0.0, 0.0, 1.0]])


def rotation_y(angle: float) -> np.ndarray:
    """Rotation about the vertical (image y) axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class Camera:
    K: np.ndarray
    width: int
    height: int
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    t: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def P(self) -> np.ndarray:
        """3x4 projection matrix K [R | t]."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def principal_point(self) -> np.ndarray:
        return self.K[:2, 2]

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> pixels (..., 2); NaN where a point is behind the camera."""
        cam = points @ self.R.T + self.t
        z = cam[..., 2:3]
        pix = (cam @ self.K.T)[..., :2] / np.where(z > 0, z, np.nan)
        return pix


def look_at(
    K: np.ndarray,
    width: int,
    height: int,
    centre: np.ndarray,
    target: np.ndarray,
    down: np.ndarray | None = None,
) -> Camera:
    """A camera at `centre` whose optical axis passes through `target` (world y points down)."""
    z = np.asarray(target, float) - np.asarray(centre, float)
    z /= np.linalg.norm(z)
    down = np.array([0.0, 1.0, 0.0]) if down is None else np.asarray(down, float)
    x = np.cross(down, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return Camera(K=K, width=width, height=height, R=R, t=-R @ np.asarray(centre, float))
