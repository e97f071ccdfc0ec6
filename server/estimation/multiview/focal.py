"""Focal lengths from a fundamental matrix: Bougnoux's closed form and the essential-matrix cost.

With square pixels and known principal points, F determines the two focal lengths unless the
optical axes meet (coplanar axes make Bougnoux's denominator vanish). `essential_cost` is the
Mendonça-Cipolla criterion ESSAC minimises: E = K2ᵀ F K1 is essential iff its two non-zero
singular values are equal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def epipoles(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right and left null vectors: F e1 = 0 and Fᵀ e2 = 0."""
    U, _, Vt = np.linalg.svd(F)
    return Vt[-1], U[:, -1]


def bougnoux(F: np.ndarray, pp1: np.ndarray, pp2: np.ndarray) -> tuple[float, float]:
    """Closed-form (f1, f2) from F (x2ᵀ F x1 = 0) and the principal points; NaN where the
    squared focal comes out negative or the configuration is degenerate."""
    e1, e2 = epipoles(F)
    p1, p2 = np.append(pp1, 1.0), np.append(pp2, 1.0)
    I = np.diag([1.0, 1.0, 0.0])

    def squared(F: np.ndarray, e2: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
        num = p2 @ skew(e2) @ I @ F @ np.outer(p1, p1) @ F.T @ p2
        den = p2 @ skew(e2) @ I @ F @ I @ F.T @ p2
        return -num / den if abs(den) > 1e-300 else np.nan

    f1sq, f2sq = squared(F, e2, p1, p2), squared(F.T, e1, p2, p1)
    root = lambda v: float(np.sqrt(v)) if np.isfinite(v) and v > 0 else float("nan")  # noqa: E731
    return root(f1sq), root(f2sq)


def essential_cost(F: np.ndarray, f1: ArrayLike, f2: ArrayLike, pp1: np.ndarray, pp2: np.ndarray) -> np.ndarray:
    """(σ1 − σ2) / σ2 of E = K2ᵀ F K1 for focal arrays of any (broadcast) shape; 0 = valid."""
    f1, f2 = np.broadcast_arrays(np.asarray(f1, float), np.asarray(f2, float))
    K1 = np.zeros(f1.shape + (3, 3))
    K2 = np.zeros(f1.shape + (3, 3))
    for K, f, pp in ((K1, f1, pp1), (K2, f2, pp2)):
        K[..., 0, 0] = K[..., 1, 1] = f
        K[..., 0, 2], K[..., 1, 2] = pp
        K[..., 2, 2] = 1.0
    E = np.swapaxes(K2, -1, -2) @ F @ K1
    s = np.linalg.svd(E, compute_uv=False)
    return (s[..., 0] - s[..., 1]) / np.maximum(s[..., 1], 1e-300)


# Focal lengths a phone or webcam can have, as multiples of the image diagonal: 0.3 is a ~118°
# diagonal field of view (an ultra-wide lens), 3 a ~19° one (a 3x telephoto).
PLAUSIBLE_FOCAL = (0.3, 3.0)


def plausible_focals(width: float, height: float) -> tuple[float, float]:
    """(lowest, highest) plausible focal length in px of a width x height image."""
    diagonal = float(np.hypot(width, height))
    return PLAUSIBLE_FOCAL[0] * diagonal, PLAUSIBLE_FOCAL[1] * diagonal


def is_plausible(focal: float, width: float, height: float) -> bool:
    low, high = plausible_focals(width, height)
    return bool(np.isfinite(focal) and low <= focal <= high)


@dataclass(frozen=True)
class FocalPrior:
    """A weak prior on an undeclared focal length: log(f / (centre × image diagonal)) ~ N(0, sigma).

    A browser cannot read a phone's focal length, but phones' main and front cameras are a narrow
    family: 22-28 mm 35 mm-equivalent, i.e. f = 0.51-0.65 × the diagonal of the full 4:3 sensor
    (43.27 mm for the equivalent); a 16:9 video frame is a crop of the same width (1.09× shorter
    diagonal), and video stabilisation crops 0-20 % more: f ≈ 0.55-0.85 × the frame's diagonal
    (docs/multiview.md shows the arithmetic). The centre is that range's geometric middle, and
    ±2 sigma spans it. Two phones aimed at one person leave their focal lengths nearly
    unobservable along one direction (Bougnoux's degenerate case); the prior settles that
    direction and weighs nothing where the images do determine f.
    """

    centre: float = 0.68  # f / image diagonal
    sigma: float = 0.12  # in log f: ±2 sigma = 0.54-0.86 × the diagonal

    def focal(self, width: float, height: float) -> float:
        """The prior's centre in px for a width x height image."""
        return self.centre * float(np.hypot(width, height))

    def z(self, focal: ArrayLike, width: float, height: float) -> np.ndarray:
        """Standardised deviation log(f / centre) / sigma (the penalty is z²/2)."""
        return np.log(np.asarray(focal, float) / self.focal(width, height)) / self.sigma

    def describe(self) -> str:
        return f"a phone-video focal prior ({self.centre:g} × the image diagonal, ±{self.sigma:.0%} σ)"
