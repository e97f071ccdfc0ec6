"""The full-body DH model (kinematics.full_body) as flat tables, and compiled forward kinematics.

The skeleton fit evaluates thousands of candidate bodies per frame; numpy's per-call overhead on
4x4 matrices would cost more than the arithmetic, so the chain is flattened once into arrays and
walked in numba. Lengths and widths stay inputs, so the same kernel serves the T-pose length fit.
A test holds the compiled joints equal to body.joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from server.estimation.kinematics import full_body

LENGTH_NAMES = ("l1", "l2", "head", "torso", "thigh", "shank")
# joints in body.JOINTS order as (part, frame); center_torso (index 7) is the torso's midpoint
_JOINT_FRAMES = (
    ("torso", 0),
    ("left_arm", 0),
    ("right_arm", 0),
    ("left_arm", 3),
    ("left_arm", 4),
    ("right_arm", 3),
    ("right_arm", 4),
    ("torso", 0),
    ("torso", 3),
    ("left_leg", 0),
    ("left_leg", 3),
    ("left_leg", 4),
    ("right_leg", 0),
    ("right_leg", 3),
    ("right_leg", 4),
    ("head", 3),
)


@dataclass(frozen=True)
class BodyTable:
    rows: np.ndarray  # (R, 8): part, variable (-1 fixed), sign, offset, d index, a index, d const, a const, alpha
    base0: np.ndarray  # (P, 4, 4) part bases at zero widths
    base_sw: np.ndarray  # (P, 4, 4) change per metre of shoulder width
    base_hw: np.ndarray  # (P, 4, 4) change per metre of hip width
    parent: np.ndarray  # (P, 2) parent part and frame, -1 for none
    joint_frames: np.ndarray  # (16, 2) part and frame of each joint


def build_table() -> BodyTable:
    zero, sw, hw = full_body(0.0, 0.0), full_body(1.0, 0.0), full_body(0.0, 1.0)
    names = list(zero)
    rows, parent = [], []
    for p, name in enumerate(names):
        part = zero[name]
        for r in part.chain.rows:
            d_idx = LENGTH_NAMES.index(r.d) if isinstance(r.d, str) else -1
            a_idx = LENGTH_NAMES.index(r.a) if isinstance(r.a, str) else -1
            rows.append(
                [
                    p,
                    -1 if r.variable is None else r.variable,
                    r.sign,
                    r.offset,
                    d_idx,
                    a_idx,
                    0.0 if d_idx >= 0 else float(r.d),
                    0.0 if a_idx >= 0 else float(r.a),
                    r.alpha,
                ]
            )
        parent.append([-1, -1] if part.parent is None else [names.index(part.parent[0]), part.parent[1]])
    base0 = np.stack([zero[n].chain.base for n in names])
    return BodyTable(
        np.array(rows, dtype=float),
        base0,
        np.stack([sw[n].chain.base for n in names]) - base0,
        np.stack([hw[n].chain.base for n in names]) - base0,
        np.array(parent, dtype=np.int64),
        np.array([[names.index(p), f] for p, f in _JOINT_FRAMES], dtype=np.int64),
    )


TABLE = build_table()


@numba.njit(cache=True, fastmath=True)
def _mul4(a, b, out):  # pragma: no cover - compiled
    """out = a @ b for 4x4 rigid transforms, written out: numba's `@` calls BLAS, whose per-call
    cost on a 4x4 was most of the skeleton fit's time."""
    for i in range(3):
        a0, a1, a2, a3 = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
        for j in range(4):
            out[i, j] = a0 * b[0, j] + a1 * b[1, j] + a2 * b[2, j] + a3 * b[3, j]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@numba.njit(cache=True, fastmath=True)
def body_joints_kernel(
    q, root, lengths, sw, hw, rows, base0, base_sw, base_hw, parent, joint_frames, out
):  # pragma: no cover - compiled
    """Joints (16, 3) of one body into `out`: q (20,), root (3,), lengths (6,)."""
    n_parts = base0.shape[0]
    frames = np.empty((n_parts, 5, 4, 4))
    m = np.empty((4, 4))
    base = np.empty((4, 4))
    row = 0
    for p in range(n_parts):
        for i in range(4):
            for j in range(4):
                base[i, j] = base0[p, i, j] + sw * base_sw[p, i, j] + hw * base_hw[p, i, j]
        if parent[p, 0] >= 0:
            _mul4(frames[parent[p, 0], parent[p, 1]], base, frames[p, 0])
        else:
            frames[p, 0] = base
        k = 0
        while row < rows.shape[0] and int(rows[row, 0]) == p:
            var = int(rows[row, 1])
            theta = rows[row, 3] + (rows[row, 2] * q[var] if var >= 0 else 0.0)
            d = lengths[int(rows[row, 4])] if rows[row, 4] >= 0 else rows[row, 6]
            a = lengths[int(rows[row, 5])] if rows[row, 5] >= 0 else rows[row, 7]
            alpha = rows[row, 8]
            ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
            m[0, 0], m[0, 1], m[0, 2], m[0, 3] = ct, -st * ca, st * sa, a * ct
            m[1, 0], m[1, 1], m[1, 2], m[1, 3] = st, ct * ca, -ct * sa, a * st
            m[2, 0], m[2, 1], m[2, 2], m[2, 3] = 0.0, sa, ca, d
            m[3, 0], m[3, 1], m[3, 2], m[3, 3] = 0.0, 0.0, 0.0, 1.0
            _mul4(frames[p, k], m, frames[p, k + 1])
            k += 1
            row += 1
    for j in range(joint_frames.shape[0]):
        for c in range(3):
            out[j, c] = frames[joint_frames[j, 0], joint_frames[j, 1], c, 3] + root[c]
    for c in range(3):  # center_torso: halfway down the torso
        out[7, c] = 0.5 * (out[0, c] + out[8, c])
