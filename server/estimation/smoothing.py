"""Causal keypoint smoothing with the One Euro filter (Casiez et al., CHI 2012).

Detector noise of a few pixels makes a monocular depth estimate flicker (a foreshortened forearm
is indistinguishable from a noisy one), so keypoints are low-pass filtered before estimation. The
One Euro filter adapts its cut-off to the speed: smooth when the arm is still, little lag when it
moves. Masked joints (NaN) do not update the state; a joint unseen for longer than `reset_after`
seconds starts afresh.
"""

from __future__ import annotations

import numpy as np


def _alpha(cutoff: np.ndarray | float, dt: float) -> np.ndarray:
    tau = 1.0 / (2 * np.pi * np.asarray(cutoff))
    return 1.0 / (1.0 + tau / dt)


class OneEuroFilter:
    def __init__(self, min_cutoff: float = 1.0, beta: float = 0.02, d_cutoff: float = 1.0,
                 reset_after: float = 0.5):  # fmt: skip
        self.min_cutoff, self.beta, self.d_cutoff, self.reset_after = min_cutoff, beta, d_cutoff, reset_after
        self.x: np.ndarray | None = None
        self.dx: np.ndarray | None = None
        self.seen: np.ndarray | None = None  # time each joint was last updated

    def __call__(self, xy: np.ndarray, t: float) -> np.ndarray:
        """Filtered copy of xy (..., 2); NaN entries stay NaN."""
        xy = np.asarray(xy, dtype=float)
        ok = np.isfinite(xy).all(-1)
        if self.x is None:
            self.x, self.dx = xy.copy(), np.zeros_like(xy)
            self.seen = np.where(ok, t, -np.inf)
            return xy.copy()
        dt = np.maximum(t - self.seen, 1e-3)[..., None]
        fresh = ok & ((t - self.seen) > self.reset_after)
        dx = (xy - self.x) / dt
        a_d = _alpha(self.d_cutoff, dt)
        dx_hat = a_d * dx + (1 - a_d) * self.dx
        cutoff = self.min_cutoff + self.beta * np.linalg.norm(dx_hat, axis=-1, keepdims=True)
        a = _alpha(cutoff, dt)
        x_hat = a * xy + (1 - a) * self.x
        update = (ok & ~fresh)[..., None]
        self.x = np.where(update, x_hat, np.where(fresh[..., None], xy, self.x))
        self.dx = np.where(update, dx_hat, np.where(fresh[..., None], 0.0, self.dx))
        self.seen = np.where(ok, t, self.seen)
        return np.where(ok[..., None], self.x, np.nan)
