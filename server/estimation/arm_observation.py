"""What the arm fitness compares against (B lanes, V views), and numpy-side fitness helpers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.estimation.arm_kernels import ORTHOGRAPHIC, TABLE, arm_points_many, fitness_many, residuals_one
from server.estimation.kinematics import ARM_RANGES_BY_SIDE


@dataclass
class ArmObservation:
    """What the fitness compares against, for B lanes and V views.

    target (B, V, 2, 2): elbow and wrist pixels per view; weight (B, V, 2): joint weights (0 for a
    masked joint); lengths (B, 2): l1, l2; side (B,): 0 left, 1 right; per view: rot (B, V, 3, 3)
    and trans (B, V, 3) take shoulder-relative points of the person frame into the view's camera
    frame (trans is the shoulder's position; perspective only), anchor (B, V, 2) is the shoulder's
    pixel (orthographic only), intrinsics (B, V, 4) fx, fy, cx, cy (perspective only); mode (V,).
    world (B, 2, 3): the pose model's own elbow and wrist about the shoulder in the person frame,
    scaled to the lane's limb lengths, and world_ok (B, 2) 1 where a lane's upper arm / forearm
    has a depth target (the depth prior of `SSGAConfig.prior_world`); None: no lane has them.
    previous (B, 4): the lane's estimate in the previous frame and previous_ok (B,) its weight
    (0: none; the smoothness term of `SSGAConfig.smoothness`); None: no lane has one.
    """

    target: np.ndarray
    weight: np.ndarray
    lengths: np.ndarray
    side: np.ndarray
    rot: np.ndarray
    trans: np.ndarray
    anchor: np.ndarray
    intrinsics: np.ndarray
    mode: np.ndarray
    world: np.ndarray | None = None
    world_ok: np.ndarray | None = None
    previous: np.ndarray | None = None
    previous_ok: np.ndarray | None = None

    @property
    def lanes(self) -> int:
        return self.target.shape[0]

    @property
    def ranges(self) -> np.ndarray:
        return ARM_RANGES_BY_SIDE[self.side]

    def packed(self) -> tuple:
        return (
            np.ascontiguousarray(self.target, dtype=np.float64),
            np.ascontiguousarray(self.weight, dtype=np.float64),
            np.ascontiguousarray(self.lengths, dtype=np.float64),
            np.ascontiguousarray(self.side, dtype=np.int64),
            np.ascontiguousarray(self.rot, dtype=np.float64),
            np.ascontiguousarray(self.trans, dtype=np.float64),
            np.ascontiguousarray(self.anchor, dtype=np.float64),
            np.ascontiguousarray(self.intrinsics, dtype=np.float64),
            np.ascontiguousarray(self.mode, dtype=np.int64),
            np.ascontiguousarray(np.zeros((self.lanes, 2, 3)) if self.world is None else self.world, dtype=np.float64),
            np.ascontiguousarray(
                np.zeros((self.lanes, 2)) if self.world_ok is None else self.world_ok, dtype=np.float64
            ),
            np.ascontiguousarray(
                np.zeros((self.lanes, 4)) if self.previous is None else self.previous, dtype=np.float64
            ),
            np.ascontiguousarray(
                np.zeros(self.lanes) if self.previous_ok is None else self.previous_ok, dtype=np.float64
            ),
        )

    @classmethod
    def orthographic(
        cls, target: np.ndarray, weight: np.ndarray, lengths: np.ndarray, side: np.ndarray, anchor: np.ndarray
    ) -> ArmObservation:
        """One orthographic view: target (B, 2, 2), weight (B, 2), anchor (B, 2)."""
        b = target.shape[0]
        return cls(target[:, None], weight[:, None], lengths, side,
                   np.broadcast_to(np.eye(3), (b, 1, 3, 3)).copy(), np.zeros((b, 1, 3)),
                   anchor[:, None], np.zeros((b, 1, 4)), np.array([ORTHOGRAPHIC]))  # fmt: skip

    def residual_size(self) -> int:
        return self.target.shape[1] * 4 + 10


def _prior(prior: tuple[float, ...]) -> tuple[float, float, float, float, float, float]:
    """(behind, frontal, shoulder limits, pose-model depth, smoothness, length tolerance); missing ones are off."""
    full = [float(v) for v in prior] + [0.0] * (6 - len(prior))
    return full[0], full[1], full[2], full[3], full[4], full[5]


def fitness(cands: np.ndarray, obs: ArmObservation, prior: tuple[float, ...] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Fitness (B, N) of candidate joint vectors (B, N, 4); lower is better."""
    cands = np.ascontiguousarray(cands, dtype=np.float64)
    out = np.empty(cands.shape[:2])
    fitness_many(cands, obs.packed(), TABLE, _prior(prior), out)
    return out


def residuals(g: np.ndarray, lane: int, packed: tuple, prior: tuple[float, ...] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Residual vector of one lane (for least-squares solvers)."""
    g = np.ascontiguousarray(g, dtype=np.float64)
    return residuals_one(g, lane, packed, TABLE, _prior(prior))


def both_arm_points(angles: np.ndarray, l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """Compiled equivalent of `kinematics.both_arms` with zero shoulder width: (..., 2, 3, 3)
    shoulder/elbow/wrist of each arm about its own shoulder, for angles (..., 2, 4) and lengths
    (..., 2). Per-frame output paths use it: numpy's per-call overhead dwarfs 2 arms of arithmetic."""
    angles = np.asarray(angles, dtype=np.float64)
    lead = angles.shape[:-2]
    flat = np.ascontiguousarray(angles.reshape(-1, 4))
    lengths = np.stack(np.broadcast_arrays(np.asarray(l1, dtype=float), np.asarray(l2, dtype=float)), -1)
    lengths = np.ascontiguousarray(np.broadcast_to(lengths, lead + (2, 2)).reshape(-1, 2))
    side = np.tile(np.array([0, 1], dtype=np.int64), len(flat) // 2)
    out = np.empty((len(flat), 3, 3))
    arm_points_many(flat, lengths, side, TABLE, out)
    return out.reshape(lead + (2, 3, 3))
