"""Every game move is also an exercise: score a slice of a player's movement against a pose template.

The slice is the player's estimated angle trajectory between two room times; the reference is the
part of the pose template that the move asks for (e.g. rest → into the pose → hold, its first
2.5 s). The DTW distance is the same as the exercise room's (lower is better, for researchers);
`quality` is the movement match of server/estimation/repetitions.py / 100 (1 for the template's
movement, 0 for standing still), the number players and caregivers see (as 0-100) and the game's
encouragement points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.estimation.dtw import dtw
from server.estimation.range_of_motion import range_of_motion
from server.estimation.repetitions import movement_match, template_model
from server.estimation.templates import load_template


@dataclass(frozen=True)
class Sample:
    t: float  # room time
    angles: np.ndarray  # (2, 4)
    pose: str | None  # the per-frame classification


@dataclass(frozen=True)
class ExerciseScore:
    dtw_score: float
    quality: float
    pose_accuracy: float | None
    frames: int
    range_of_motion: dict | None = None  # degrees, server/estimation/range_of_motion.py


def template_part(name: str, until_s: float) -> np.ndarray:
    tpl = load_template(name)
    return tpl.angles[: max(2, int(round(until_s * tpl.fps)))]


def score_movement(
    samples: list[Sample], template: str, until_s: float, pose_window: tuple[float, float]
) -> ExerciseScore | None:
    """DTW of the samples against the template's first `until_s` seconds; pose accuracy is the share
    of samples inside `pose_window` (room times) classified as the template's pose. None when the
    player was not seen at all during the slice."""
    if not samples:
        return None
    ref = template_part(template, until_s)
    moved = np.array([s.angles for s in samples])
    distance = dtw(moved, ref)
    quality = movement_match(moved, template_model(template, until_s)).score / 100.0
    lo, hi = pose_window
    inside = [s.pose == template for s in samples if lo <= s.t <= hi]
    accuracy = sum(inside) / len(inside) if inside else None
    return ExerciseScore(distance, quality, accuracy, len(samples), range_of_motion(s.angles for s in samples))
