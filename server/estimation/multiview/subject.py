"""The subject of a session: the one person whose keypoints calibrate the cameras.

Self-calibration pairs one person's joints across two views and scales the result by that
person's limbs, so a background figure (another resident walking by, a caregiver) must not enter
it: their joints belong to another body, and their limbs to another size. The subject is the
person seen longest and largest in the reference camera (the sum over frames of their keypoints'
bounding-box diagonal), or the one the operator names.
"""

from __future__ import annotations

import warnings

import numpy as np


def presence(keypoints: np.ndarray) -> np.ndarray:
    """(P,) how long and how large each person slot of (T, P, 17, 2) was seen: the sum over
    frames of the bounding-box diagonal of their observed keypoints (px · frames)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        extent = np.nanmax(keypoints, axis=2) - np.nanmin(keypoints, axis=2)  # (T, P, 2)
    size = np.hypot(extent[..., 0], extent[..., 1])
    return np.nansum(np.where(np.isfinite(size), size, 0.0), axis=0)


def choose_subject(keypoints: np.ndarray, person: int | None = None) -> tuple[int, str]:
    """(slot, why) of the subject among the reference camera's (T, P, 17, 2) person slots;
    `person` is the operator's choice (a slot of the output's `person`), used when it was seen.
    Raises ValueError when the chosen person never appears."""
    seen = presence(keypoints)
    if person is not None:
        if not 0 <= person < len(seen) or seen[person] <= 0:
            present = [int(p) for p in np.flatnonzero(seen > 0)]
            raise ValueError(f"person {person} is not in the reference camera (people seen: {present})")
        return person, "chosen with --person"
    frames = int(np.isfinite(keypoints[:, int(np.argmax(seen))]).any(axis=(1, 2)).sum())
    return int(np.argmax(seen)), f"seen longest and largest: {frames} of {len(keypoints)} frames"


def ranked(keypoints: np.ndarray, frames: np.ndarray, most: int) -> list[int]:
    """Up to `most` person slots of (T, P, 17, 2), largest presence over `frames` first, that
    were seen there at all: the candidates for the subject in another camera."""
    seen = presence(keypoints[frames])
    order = [int(p) for p in np.argsort(-seen) if seen[p] > 0]
    return order[:most]
