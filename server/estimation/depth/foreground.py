"""Foreground by frame difference against the empty scene, cleaned by a median filter (thesis §3.2.2).

The background is the per-pixel median of the first frames (or an empty scene given outright); a
pixel is foreground where it is measured and nearer than the background by at least `min_change`
and four times the sensor's noise at that depth, or where the background had no return. The
median filter removes the speckle that sensor noise and lost pixels leave in the difference mask.
"""

from __future__ import annotations

import cv2
import numpy as np

from server.estimation.depth.frames import MAX_VALID_MM


class Foreground:
    def __init__(self, learn_frames: int = 10, min_change_mm: int = 60, median: int = 5):
        self.learn_frames, self.min_change_mm, self.median = learn_frames, min_change_mm, median
        self._learning: list[np.ndarray] = []
        self.background: np.ndarray | None = None

    def set_background(self, depth_mm: np.ndarray) -> None:
        self.background = depth_mm.astype(np.int32)

    @property
    def ready(self) -> bool:
        return self.background is not None

    def mask(self, depth_mm: np.ndarray) -> np.ndarray | None:
        """The foreground mask (H, W) of a frame, or None while the background is being learnt."""
        if self.background is None:
            self._learning.append(depth_mm)
            if len(self._learning) >= self.learn_frames:
                stack = np.stack(self._learning).astype(float)
                stack[stack == 0] = np.nan
                with np.errstate(all="ignore"):
                    bg = np.nanmedian(stack, axis=0)
                self.background = np.nan_to_num(bg, nan=0.0).astype(np.int32)
                self._learning = []
            return None
        if depth_mm.shape != self.background.shape:
            return None
        d = depth_mm.astype(np.int32)
        valid = (d > 0) & (d < MAX_VALID_MM)
        # the change must also beat the sensor's own noise there (render.py's σ(z), four times)
        z = self.background / 1000.0
        noise_mm = 4000.0 * (0.0012 + 0.0019 * (z - 0.4) ** 2)
        nearer = (self.background == 0) | (self.background - d >= np.maximum(self.min_change_mm, noise_mm))
        raw = (valid & nearer).astype(np.uint8) * 255
        return cv2.medianBlur(raw, self.median) > 0
