"""Generated depth scenes with known truth: a capsule body doing an arm exercise in a room.

Each scene starts with a held T-pose (the calibration the thesis asks for), moves smoothly to the
motion's start, then repeats the motion at a given tempo. Used by the tests and bench/depth_skeleton.py.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from server.estimation.depth.body import BodyShape
from server.estimation.depth.frames import DepthFrame, DepthIntrinsics
from server.estimation.depth.render import Room, SensorFaults, render_depth
from server.estimation.depth.skeleton import T_POSE


def _arms(left: tuple[float, float, float, float]) -> np.ndarray:
    """Both arms doing the same (mirrored) motion: left θ1..θ4; the right mirrors θ3, θ4."""
    q = T_POSE.copy()
    q[0:4] = left
    q[4:8] = left[0], left[1], -left[2], -left[3]
    return q


MOTIONS: dict[str, Callable[[float], np.ndarray]] = {
    # phase in [0, 1) of one repetition
    "raise_sideways": lambda p: _arms((0.0, 0.0, 0.3 + 1.9 * 0.5 * (1 - np.cos(2 * np.pi * p)), 0.0)),
    "raise_forward": lambda p: _arms((0.0, 1.3 * 0.5 * (1 - np.cos(2 * np.pi * p)), 0.25, 0.1)),
    "elbow_bend": lambda p: _arms((0.0, 0.3, 0.4, 1.8 * 0.5 * (1 - np.cos(2 * np.pi * p)))),
    "wave": lambda p: _arms((0.6, 0.2, 1.9, 0.9 + 0.6 * np.sin(2 * np.pi * p))),
    "swing": lambda p: _arms(
        (0.0, 0.7 * np.sin(2 * np.pi * p), np.pi / 2 - 0.5 * np.sin(2 * np.pi * p), 0.6 * (1 - np.cos(2 * np.pi * p)))
    ),
}


@dataclass(frozen=True)
class DepthScene:
    motion: str = "raise_sideways"
    shape: BodyShape = BodyShape()
    root: tuple[float, float, float] = (0.0, -0.3, 2.5)
    tpose_frames: int = 15
    transition_frames: int = 20  # from the T-pose to the motion's start, as a person would move
    frames: int = 90
    period_s: float = 3.0
    fps: float = 30.0
    intrinsics: DepthIntrinsics = DepthIntrinsics.default()
    room: Room = Room()
    faults: SensorFaults | None = SensorFaults()
    seed: int = 0

    def pose(self, i: int) -> np.ndarray:
        start = MOTIONS[self.motion](0.0)
        if i < self.tpose_frames:
            return T_POSE.copy()
        i -= self.tpose_frames
        if i < self.transition_frames:
            u = 0.5 * (1 - np.cos(np.pi * i / self.transition_frames))
            return (1 - u) * T_POSE + u * start
        i -= self.transition_frames
        return MOTIONS[self.motion]((i / self.fps / self.period_s) % 1.0)

    def background(self) -> np.ndarray:
        depth, _ = render_depth(self.intrinsics, [], self.room, self.faults, np.random.default_rng(self.seed + 99))
        return depth

    def render(self) -> Iterator[tuple[DepthFrame, np.ndarray]]:
        """(frame, true q) for every frame."""
        rng = np.random.default_rng(self.seed)
        root = np.asarray(self.root, dtype=float)
        for i in range(self.frames):
            q = self.pose(i)
            depth, _ = render_depth(self.intrinsics, [(self.shape, q, root)], self.room, self.faults, rng)
            yield DepthFrame(depth, self.intrinsics, i / self.fps, i), q
