"""Calisthenics pose classification with a confidence (thesis Table 5.1).

A posture is described by the unit directions of both upper arms and forearms (from forward
kinematics of the estimated angles), which ignores the unobservable upper-arm rotation of a
straight arm. The distance to each pose's held posture is the mean angle between corresponding
directions; confidence is a softmax over negative distances (temperature `SHARPNESS`). "rest"
(arms hanging) is a class of its own, so that no pose is claimed when the person is resting. The
game layer adds hysteresis (a pose must be held briefly) on top of this per-frame classifier.
"""

from __future__ import annotations

import numpy as np

from server.estimation.arm_observation import both_arm_points
from server.estimation.templates import CALISTHENICS_POSES, load_template

REST = "rest"
REST_ANGLES = np.array([[0.0, 0.0, 0.1, 0.05], [0.0, 0.0, -0.1, -0.05]])
SHARPNESS = 0.12  # radians: distance difference that multiplies the odds by e
MAX_DISTANCE = 0.6  # radians: farther than this from every pose -> "unknown"


def limb_directions(angles: np.ndarray) -> np.ndarray:
    """Unit directions (..., 4, 3): left upper, left fore, right upper, right fore."""
    ones = np.ones(angles.shape[:-2] + (2,))
    pts = both_arm_points(angles, ones, ones)
    seg = np.concatenate([pts[..., :, 1, :] - pts[..., :, 0, :], pts[..., :, 2, :] - pts[..., :, 1, :]], -2)
    seg = seg[..., [0, 2, 1, 3], :]
    return seg / np.linalg.norm(seg, axis=-1, keepdims=True)


def _prototypes() -> tuple[list[str], np.ndarray]:
    names = [REST, *CALISTHENICS_POSES]
    angles = np.stack([REST_ANGLES, *(load_template(n).held for n in CALISTHENICS_POSES)])
    return names, limb_directions(angles)


POSE_NAMES, _PROTOS = _prototypes()


def _overhead() -> tuple[np.ndarray, np.ndarray]:
    """A second prototype for each pose that raises an arm (the templates' held posture stops at
    ~149 deg): the raised arms straight overhead (180 deg), so that the whole overhead range,
    135-180 deg, is the same pose (issue 15). Returns (pose indices, prototypes)."""
    index, angles = [], []
    for i, name in enumerate(POSE_NAMES[1:], start=1):
        held = load_template(name).held.copy()
        raised = np.abs(held[:, 2]) > RAISED
        if raised.any():
            held[raised, 2] = np.sign(held[raised, 2]) * np.pi
            held[raised, 3] = 0.0
            index.append(i)
            angles.append(held)
    return np.array(index, dtype=int), limb_directions(np.stack(angles))


RAISED = 2.0  # radians of theta3: an arm raised above the shoulder (~115 deg)
_OVERHEAD_INDEX, _OVERHEAD = _overhead()


def pose_distances(angles: np.ndarray) -> np.ndarray:
    """Mean angle (..., poses) between the posture's limb directions and each pose's (the nearer of
    its two prototypes for a pose that raises an arm)."""
    d = limb_directions(angles)[..., None, :, :]
    dist = np.arccos(np.clip((d * _PROTOS).sum(-1), -1.0, 1.0)).mean(-1)
    overhead = np.arccos(np.clip((d * _OVERHEAD).sum(-1), -1.0, 1.0)).mean(-1)
    dist[..., _OVERHEAD_INDEX] = np.minimum(dist[..., _OVERHEAD_INDEX], overhead)
    return dist


def classify(angles: np.ndarray) -> tuple[str, float, np.ndarray]:
    """(pose name or "unknown", confidence, probabilities over POSE_NAMES) for angles (2, 4)."""
    dist = pose_distances(np.asarray(angles, dtype=float))
    logits = -dist / SHARPNESS
    prob = np.exp(logits - logits.max())
    prob /= prob.sum()
    best = int(np.argmin(dist))
    if dist[best] > MAX_DISTANCE:
        return "unknown", float(1.0 - prob.max()), prob
    return POSE_NAMES[best], float(prob[best]), prob
