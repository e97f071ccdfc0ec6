"""A person's body measures in metres, and where they came from.

Monocular estimation and multi-camera self-calibration both need limb lengths before they have
seen a T-pose; the best source available wins: lengths measured earlier (a stored session or a
held T-pose), else lengths scaled from the person's height, else the population's proportions.
The proportions are Drillis & Contini's segment lengths as fractions of stature (as tabulated in
Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Fig. 4.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

UPPER_ARM_PER_HEIGHT = 0.186  # shoulder joint to elbow
FOREARM_PER_HEIGHT = 0.146  # elbow to wrist
SHOULDER_WIDTH_PER_HEIGHT = 0.259  # across the shoulders
DEFAULT_HEIGHT_M = 1.60  # a typical older adult (the thesis's centres are in Japan)

Source = Literal["measured", "height", "proportions"]


@dataclass(frozen=True)
class BodyMeasures:
    """Limb lengths in metres; `source` says which of the three sources gave them."""

    upper_arm: float
    forearm: float
    shoulder_width: float
    source: Source

    @classmethod
    def from_height(cls, height_m: float, source: Source = "height") -> BodyMeasures:
        if not 0.5 <= height_m <= 2.5:
            raise ValueError(f"height {height_m} m is outside 0.5-2.5 m")
        return cls(
            UPPER_ARM_PER_HEIGHT * height_m, FOREARM_PER_HEIGHT * height_m, SHOULDER_WIDTH_PER_HEIGHT * height_m, source
        )

    @classmethod
    def from_lengths(cls, upper_arm: float, forearm: float, shoulder_width: float) -> BodyMeasures:
        """A person's measured proportions from lengths in any unit (e.g. a camera's pixels): the
        scale is set so that the shoulder width is the population's, since only the ratios
        carry over to another camera or distance."""
        if min(upper_arm, forearm, shoulder_width) <= 0:
            raise ValueError("lengths must be positive")
        k = SHOULDER_WIDTH_PER_HEIGHT * DEFAULT_HEIGHT_M / shoulder_width
        return cls(upper_arm * k, forearm * k, shoulder_width * k, "measured")

    @classmethod
    def proportions(cls) -> BodyMeasures:
        """The population's measures, for a person of whom nothing is known."""
        return cls.from_height(DEFAULT_HEIGHT_M, source="proportions")
