"""Denavit-Hartenberg forward kinematics (thesis eq. 3.19), batched over any leading axes.

Each row of a DH table maps a joint variable q to one standard DH transform
    T = Rot_z(sign*q + offset) . Trans_z(d) . Trans_x(a) . Rot_x(alpha)
and the chain is base . T_1 . T_2 ... The thesis's printed tables are garbled (SPEC §2), so the arm
table below is our own; tests/unit/test_kinematics.py proves that it realises the four motions.

Coordinates are the camera-aligned person frame: x right in the image, y down, z away from the
camera, origin at the shoulder. The person faces the camera, so their left arm is on image right.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

HALF_PI = np.pi / 2


@dataclass(frozen=True)
class DHRow:
    """One joint: `variable` indexes the joint vector (None for a fixed link)."""

    variable: int | None
    sign: float = 1.0
    offset: float = 0.0
    d: float | str = 0.0  # a number, or the name of a length parameter ("l1")
    a: float | str = 0.0
    alpha: float = 0.0


@dataclass(frozen=True)
class DHChain:
    """A serial chain: a fixed base transform, rows, and which frames are named points."""

    rows: tuple[DHRow, ...]
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    points: dict[str, int] = field(default_factory=dict)  # name -> frame index (0 = base)

    def resolve(self, lengths: Mapping[str, ArrayLike]) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """d and a of every row as arrays broadcastable against the lengths."""

        def value(v: float | str) -> np.ndarray:
            return np.asarray(lengths[v] if isinstance(v, str) else v, dtype=float)

        return tuple((value(r.d), value(r.a)) for r in self.rows)


def dh_matrix(theta: ArrayLike, d: ArrayLike, a: ArrayLike, alpha: ArrayLike) -> np.ndarray:
    """Standard DH transform (eq. 3.19) for broadcastable inputs; returns (..., 4, 4)."""
    theta, d, a, alpha = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (theta, d, a, alpha)))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2], out[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2], out[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    out[..., 2, 1], out[..., 2, 2], out[..., 2, 3] = sa, ca, d
    out[..., 3, 3] = 1.0
    return out


def chain_frames(chain: DHChain, q: np.ndarray, lengths: Mapping[str, ArrayLike]) -> np.ndarray:
    """All frames of the chain for joint vectors q (..., n); returns (..., rows + 1, 4, 4).

    Lengths broadcast against q's leading axes (e.g. one l1 per person).
    """
    q = np.asarray(q, dtype=float)
    frames = [np.broadcast_to(chain.base, (*q.shape[:-1], 4, 4))]
    for row, (d, a) in zip(chain.rows, chain.resolve(lengths), strict=True):
        theta = row.offset + (0.0 if row.variable is None else row.sign * q[..., row.variable])
        frames.append(frames[-1] @ dh_matrix(theta, d, a, row.alpha))
    return np.stack(frames, axis=-3)


def chain_points(chain: DHChain, q: np.ndarray, lengths: Mapping[str, ArrayLike]) -> dict[str, np.ndarray]:
    """Named points of the chain, each (..., 3)."""
    frames = chain_frames(chain, q, lengths)
    return {name: frames[..., i, :3, 3] for name, i in chain.points.items()}


# --- Limbs --------------------------------------------------------------------------------
# A limb's joint vector is (axial rotation, forward/backward, sideways, bend): for the arm that is
# theta1..theta4 of SPEC §2. Left limb: R = Rz(-side) Rx(-fwd) Ry(-rot) Rx(-bend) acting on "down"
# (+y): `side` raises the limb sideways towards +x, `fwd` swings it towards the camera (-z), `rot`
# turns it about its own axis (positive = forearm up in a T-pose), `bend` flexes the middle joint
# (forearm forward when the arm hangs; a knee uses bend_sign=-1 so the shank goes backward).
def limb_rows(first: int, upper: str, lower: str, bend_sign: float = 1.0) -> tuple[DHRow, ...]:
    return (
        DHRow(variable=first + 2, sign=-1.0, offset=HALF_PI, alpha=HALF_PI),  # sideways, camera axis
        DHRow(variable=first + 1, sign=-1.0, offset=HALF_PI, alpha=HALF_PI),  # forward, lateral axis
        DHRow(variable=first, sign=-1.0, offset=0.0, d=upper, alpha=-HALF_PI),  # about the limb axis
        DHRow(variable=first + 3, sign=-bend_sign, offset=-HALF_PI, a=lower),  # middle joint
    )


def mirrored(rows: tuple[DHRow, ...], first: int) -> tuple[DHRow, ...]:
    """The mirror image through the sagittal plane (used with a reflecting base): the sideways and
    bend variables change sign, which is why the right arm's theta3, theta4 are (mostly) negative."""
    flip = (first + 2, first + 3)
    return tuple(DHRow(r.variable, -r.sign if r.variable in flip else r.sign, r.offset, r.d, r.a, r.alpha)
                 for r in rows)  # fmt: skip


MIRROR = np.diag([-1.0, 1.0, 1.0, 1.0])
# Frame 3 of a limb at rest is this permutation of the base axes; bases mounted there undo it.
_LIMB_REST_FRAME3 = np.array([[0, 0, 1.0, 0], [0, -1.0, 0, 0], [1.0, 0, 0, 0], [0, 0, 0, 1.0]])


def translation(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    base = np.eye(4)
    base[:3, 3] = x, y, z
    return base


# --- The arm -------------------------------------------------------------------------------
_ARM_POINTS = {"shoulder": 0, "elbow": 3, "wrist": 4}
_LEFT_ARM = limb_rows(0, "l1", "l2")
ARM_CHAINS: dict[str, DHChain] = {
    "left": DHChain(_LEFT_ARM, np.eye(4), _ARM_POINTS),
    "right": DHChain(mirrored(_LEFT_ARM, 0), MIRROR, _ARM_POINTS),
}

# Joint ranges: (4, 2) [min, max] per variable, per side. SPEC §2's Table 3.4 stops theta3 at
# 135 degrees, which leaves arms raised overhead outside the model; a real shoulder elevates to
# 180 and crosses the midline a little in front of the chest, so theta3 spans [-30, 180] degrees
# (mirrored on the right). The shoulder's limits that depend on the direction (how far behind the
# body, how far across it) are a fitness term: `arm_kernels.shoulder_limit_excess`.
_MEDIAL = np.pi / 6
ARM_RANGES: dict[str, np.ndarray] = {
    "left": np.array([[-HALF_PI, HALF_PI], [-HALF_PI, HALF_PI], [-_MEDIAL, np.pi], [0.0, 0.75 * np.pi]]),
    "right": np.array([[-HALF_PI, HALF_PI], [-HALF_PI, HALF_PI], [-np.pi, _MEDIAL], [-0.75 * np.pi, 0.0]]),
}
ARM_RANGES_BY_SIDE = np.stack([ARM_RANGES["left"], ARM_RANGES["right"]])  # (2, 4, 2)
T_POSE = np.array([[0.0, 0.0, HALF_PI, 0.0], [0.0, 0.0, -HALF_PI, 0.0]])  # both arms, the calibration posture


def arm_points(angles: np.ndarray, l1: np.ndarray, l2: np.ndarray, side: str) -> np.ndarray:
    """Shoulder, elbow and wrist (..., 3, 3) relative to the shoulder for angles (..., 4)."""
    lengths = {"l1": np.asarray(l1, dtype=float), "l2": np.asarray(l2, dtype=float)}
    pts = chain_points(ARM_CHAINS[side], angles, lengths)
    return np.stack([pts["shoulder"], pts["elbow"], pts["wrist"]], axis=-2)


def both_arms(angles: np.ndarray, l1: np.ndarray, l2: np.ndarray, shoulder_width: np.ndarray) -> np.ndarray:
    """Both arms (..., 2 sides, 3 joints, 3) about the shoulder midpoint.

    angles (..., 2, 4); l1, l2 (..., 2) per side; shoulder_width (...).
    """
    half = 0.5 * np.asarray(shoulder_width, dtype=float)
    left = arm_points(angles[..., 0, :], l1[..., 0], l2[..., 0], "left")
    right = arm_points(angles[..., 1, :], l1[..., 1], l2[..., 1], "right")
    left[..., 0] += half[..., None]
    right[..., 0] -= half[..., None]
    return np.stack([left, right], axis=-3)


# --- The full body (thesis Table 3.1) ------------------------------------------------------
# Twenty variables theta1..theta20 (indices 0..19): left arm 0-3, right arm 4-7, head 8-9 (nod,
# tilt), torso 10-11 (bend forward, sideways), left leg 12-15 and right leg 16-19 (hip rotation,
# flexion, abduction, knee). The root is the shoulder midpoint, as in the thesis; the legs hang
# from the end of the torso. Only the arms are estimated yet; the body is here so that the same DH
# code serves it (SPEC §1), and tests hold its geometry. Positive nod / lean bends forward.
@dataclass(frozen=True)
class BodyPart:
    chain: DHChain
    parent: tuple[str, int] | None = None  # (part, frame index) the base is relative to


def _two_axis(first: int, length: str, forward_sign: float) -> tuple[DHRow, ...]:
    """A segment hanging along +y that bends forward (variable `first`) and sideways (`first`+1)."""
    return (
        DHRow(variable=first + 1, sign=-1.0, offset=HALF_PI, alpha=HALF_PI),
        DHRow(variable=first, sign=-forward_sign, offset=HALF_PI, alpha=HALF_PI),
        DHRow(variable=None, d=length, alpha=-HALF_PI),
    )


_ROT_PI_Z = np.diag([-1.0, -1.0, 1.0, 1.0])  # turns "down" into "up" for the head


def full_body(shoulder_width: float, hip_width: float) -> dict[str, BodyPart]:
    """The body's parts in evaluation order; lengths: l1 l2 head torso thigh shank."""
    hip = _LIMB_REST_FRAME3.T
    leg = limb_rows(12, "thigh", "shank", bend_sign=-1.0)
    return {
        "left_arm": BodyPart(DHChain(_LEFT_ARM, translation(x=shoulder_width / 2), _ARM_POINTS)),
        "right_arm": BodyPart(DHChain(mirrored(limb_rows(4, "l1", "l2"), 4),
                                      translation(x=-shoulder_width / 2) @ MIRROR, _ARM_POINTS)),
        "head": BodyPart(DHChain(_two_axis(8, "head", 1.0), _ROT_PI_Z, {"neck": 0, "head": 3})),
        "torso": BodyPart(DHChain(_two_axis(10, "torso", -1.0), np.eye(4), {"shoulder_centre": 0, "hip_centre": 3})),
        "left_leg": BodyPart(DHChain(leg, hip @ translation(x=hip_width / 2), {"hip": 0, "knee": 3, "ankle": 4}),
                             parent=("torso", 3)),
        "right_leg": BodyPart(DHChain(mirrored(limb_rows(16, "thigh", "shank", -1.0), 16),
                                      hip @ translation(x=-hip_width / 2) @ MIRROR, {"hip": 0, "knee": 3, "ankle": 4}),
                              parent=("torso", 3)),
    }  # fmt: skip


def body_points(parts: dict[str, BodyPart], q: np.ndarray, lengths: dict[str, float]) -> dict[str, np.ndarray]:
    """Named joint positions (..., 3) of a body for joint vectors q (..., 20)."""
    frames: dict[str, np.ndarray] = {}
    points: dict[str, np.ndarray] = {}
    for name, part in parts.items():
        chain = part.chain
        if part.parent is not None:
            parent, index = part.parent
            chain = DHChain(chain.rows, frames[parent][..., index, :, :] @ chain.base, chain.points)
        frames[name] = chain_frames(chain, q, lengths)
        for point, i in chain.points.items():
            points[f"{name}.{point}"] = frames[name][..., i, :3, 3]
    return points
