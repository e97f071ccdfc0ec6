"""The 15-joint body of thesis eq. 3.15 on the full-body DH model of Table 3.1 (kinematics.py).

A `BodyShape` holds one person's lengths (metres) and the capsule radii that give the body volume;
`joints` maps a pose — the 20 joint variables plus the shoulder midpoint's position in camera
coordinates — to the 15 joints, and `capsules` to the segments the renderer draws and the skeleton
fit scores against.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from server.estimation.kinematics import BodyPart, body_points, full_body

JOINTS = (
    "center_shoulder",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "left_hand",
    "right_elbow",
    "right_hand",
    "center_torso",
    "center_hip",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
    "head",
)  # eq. 3.15's fifteen, and the head the model also has
J = {name: i for i, name in enumerate(JOINTS)}
ARM_JOINTS = tuple(J[n] for n in ("left_elbow", "left_hand", "right_elbow", "right_hand"))
N_VARIABLES = 20  # theta1..theta20 (kinematics.full_body)

# (from joint, to joint, radius key): the links of Fig. 3.2 as capsules
LINKS = (
    ("left_shoulder", "left_elbow", "upper_arm"),
    ("left_elbow", "left_hand", "forearm"),
    ("right_shoulder", "right_elbow", "upper_arm"),
    ("right_elbow", "right_hand", "forearm"),
    ("left_shoulder", "left_hip", "torso"),
    ("right_shoulder", "right_hip", "torso"),
    ("center_shoulder", "head", "neck"),
    ("left_hip", "left_knee", "thigh"),
    ("left_knee", "left_foot", "shank"),
    ("right_hip", "right_knee", "thigh"),
    ("right_knee", "right_foot", "shank"),
    ("center_shoulder", "center_hip", "torso"),
)  # arms first: skeleton.py relies on the order
LINK_INDEX = np.array([[J[a], J[b]] for a, b, _ in LINKS])


@dataclass(frozen=True)
class BodyShape:
    l1: float = 0.29  # upper arm
    l2: float = 0.24  # forearm, to the wrist
    head: float = 0.25
    torso: float = 0.52  # shoulder midpoint to hip midpoint
    thigh: float = 0.42
    shank: float = 0.40
    shoulder_width: float = 0.36
    hip_width: float = 0.26
    radii: tuple[tuple[str, float], ...] = (
        ("upper_arm", 0.045),
        ("forearm", 0.038),
        ("torso", 0.10),
        ("neck", 0.09),
        ("thigh", 0.07),
        ("shank", 0.05),
    )

    def scaled(self, factor: float) -> BodyShape:
        """The same proportions, `factor` times the size (a child, a tall person)."""
        return replace(
            self,
            **{
                k: getattr(self, k) * factor
                for k in ("l1", "l2", "head", "torso", "thigh", "shank", "shoulder_width", "hip_width")
            },
            radii=tuple((k, r * factor) for k, r in self.radii),
        )

    def radius(self, key: str) -> float:
        return dict(self.radii)[key]

    @property
    def link_radii(self) -> np.ndarray:
        return np.array([self.radius(key) for _, _, key in LINKS])

    def parts(self) -> dict[str, BodyPart]:
        return full_body(self.shoulder_width, self.hip_width)

    def lengths(self) -> dict[str, float]:
        return {
            "l1": self.l1,
            "l2": self.l2,
            "head": self.head,
            "torso": self.torso,
            "thigh": self.thigh,
            "shank": self.shank,
        }


def joints(shape: BodyShape, q: np.ndarray, root: np.ndarray) -> np.ndarray:
    """(..., 16, 3) joint positions in camera coordinates for q (..., 20) and root (..., 3), the
    shoulder midpoint's position (x right, y down, z away from the camera, metres)."""
    q = np.asarray(q, dtype=float)
    p = body_points(shape.parts(), q, shape.lengths())
    shoulder = p["torso.shoulder_centre"]
    hip = p["torso.hip_centre"]
    out = np.stack(
        [
            shoulder,
            p["left_arm.shoulder"],
            p["right_arm.shoulder"],
            p["left_arm.elbow"],
            p["left_arm.wrist"],
            p["right_arm.elbow"],
            p["right_arm.wrist"],
            0.5 * (shoulder + hip),
            hip,
            p["left_leg.hip"],
            p["left_leg.knee"],
            p["left_leg.ankle"],
            p["right_leg.hip"],
            p["right_leg.knee"],
            p["right_leg.ankle"],
            p["head.head"],
        ],
        axis=-2,
    )
    return out + np.asarray(root, dtype=float)[..., None, :]


def capsules(shape: BodyShape, joint_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment starts, ends (..., L, 3) and radii (L,) of the body's links."""
    return (joint_positions[..., LINK_INDEX[:, 0], :], joint_positions[..., LINK_INDEX[:, 1], :], shape.link_radii)


def arm_angles(q: np.ndarray) -> np.ndarray:
    """The arms' joint variables (..., 2, 4) in the keypoint path's layout (θ1..θ4 per side)."""
    q = np.asarray(q)
    return np.stack([q[..., 0:4], q[..., 4:8]], axis=-2)
