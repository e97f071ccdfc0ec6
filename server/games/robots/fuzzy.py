"""The fuzzy heading controller of the thesis (§5.2.3.3, Fig. 5.11, Table 5.4).

Inputs: theta, the angle from the ball's direction of motion to the direction of the target
(degrees, [-180, 180)), and d_theta, its change since the previous control step ([-90, 90)). Each
input has five Gaussian sets NB, NS, ZO, PS, PB; the outermost are shoulders (membership 1 beyond
their centre). Output: the shift angle added to the commanded heading ([-90, 90)), five Gaussian
sets NM, NS, ZO, PS, PM as printed in Table 5.4. Inference is product-sum; with output sets of
equal width, centroid defuzzification reduces to the firing-weighted mean of their centres. The
figure with the set parameters is lost; the centres and widths below are ours (docs/boccia.md).

The rule base reads as a PD law: a large error turns hard, unless the error is already closing
fast (row PB, column NB: ZO), which damps the overshoot of a ball that turns slowly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LABELS = ("NB", "NS", "ZO", "PS", "PB")
OUTPUT_LABELS = ("NM", "NS", "ZO", "PS", "PM")

# Table 5.4: rows theta (NB..PB), columns d_theta (NB..PB)
RULES = (
    ("NM", "NM", "NS", "NS", "ZO"),
    ("NM", "NS", "NS", "ZO", "PS"),
    ("NS", "NS", "ZO", "PS", "PS"),
    ("NS", "ZO", "PS", "PS", "PM"),
    ("ZO", "PS", "PS", "PM", "PM"),
)


@dataclass(frozen=True)
class GaussianSets:
    """Five Gaussian membership functions with shoulders at both ends."""

    centres: tuple[float, ...]
    width: float

    def membership(self, value: np.ndarray) -> np.ndarray:
        """(..., 5) memberships of each value."""
        v = np.asarray(value, dtype=float)[..., None]
        c = np.asarray(self.centres)
        mu = np.exp(-0.5 * ((v - c) / self.width) ** 2)
        mu[..., 0] = np.where(v[..., 0] <= c[0], 1.0, mu[..., 0])
        mu[..., -1] = np.where(v[..., 0] >= c[-1], 1.0, mu[..., -1])
        return mu


@dataclass(frozen=True)
class FuzzyHeadingController:
    theta_sets: GaussianSets = GaussianSets((-120.0, -60.0, 0.0, 60.0, 120.0), 30.0)
    d_theta_sets: GaussianSets = GaussianSets((-40.0, -20.0, 0.0, 20.0, 40.0), 10.0)
    output_centres: tuple[float, ...] = (-60.0, -25.0, 0.0, 25.0, 60.0)  # NM NS ZO PS PM

    def shift(self, theta: np.ndarray | float, d_theta: np.ndarray | float) -> np.ndarray:
        """Shift angle (degrees) for heading errors theta and their changes d_theta (degrees)."""
        theta = (np.asarray(theta, dtype=float) + 180.0) % 360.0 - 180.0
        d_theta = np.clip(np.asarray(d_theta, dtype=float), -90.0, 90.0)
        mu_t = self.theta_sets.membership(theta)
        mu_d = self.d_theta_sets.membership(d_theta)
        firing = mu_t[..., :, None] * mu_d[..., None, :]  # (..., 5, 5)
        out = np.asarray(self.output_centres)[_RULE_INDEX]
        return (firing * out).sum(axis=(-2, -1)) / firing.sum(axis=(-2, -1))


_RULE_INDEX = np.array([[OUTPUT_LABELS.index(label) for label in row] for row in RULES])
