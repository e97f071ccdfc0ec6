"""Camera projections used by the fitness: scaled orthographic (default) and full perspective.

Both map 3D points in the camera-aligned person frame (x right, y down, z away from the camera,
relative to an anchor such as the shoulder) to pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Orthographic:
    """Eq. 4.20: drop z and add the anchor's pixel position (lengths are calibrated in pixels)."""

    def project(self, points: np.ndarray, anchor_px: np.ndarray) -> np.ndarray:
        return points[..., :2] + anchor_px[..., None, :]


@dataclass(frozen=True)
class Perspective:
    """Eq. 4.1 with intrinsics K (eq. 4.23 in the synthetic experiments).

    The anchor is placed on its viewing ray at depth `depth`. With the default depth = fx, one unit
    of length is one pixel at the anchor's depth, so the pixel-calibrated limb lengths of a monocular
    T-pose keep their meaning while foreshortening and perspective shifts are modelled.
    """

    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def anchor_3d(self, anchor_px: np.ndarray, depth: np.ndarray | float | None = None) -> np.ndarray:
        z = np.asarray(self.fx if depth is None else depth, dtype=float)
        x = (anchor_px[..., 0] - self.cx) / self.fx * z
        y = (anchor_px[..., 1] - self.cy) / self.fy * z
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1)

    def project_absolute(self, points: np.ndarray) -> np.ndarray:
        z = points[..., 2]
        return np.stack([self.fx * points[..., 0] / z + self.cx, self.fy * points[..., 1] / z + self.cy], axis=-1)

    def project(self, points: np.ndarray, anchor_px: np.ndarray, depth: np.ndarray | float | None = None) -> np.ndarray:
        return self.project_absolute(points + self.anchor_3d(anchor_px, depth)[..., None, :])
