"""Generated depth scenes of people walking in front of a depth camera, for tests and benches.

The thesis's Tables 5.5-5.8 rebuilt: one person, or two walking side by side towards the camera
and back at a far, middle or near distance from each other; rendered by the capsule renderer
(depth/render.py), so a person nearer the camera hides part of the other.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from server.estimation.depth.body import BodyShape
from server.estimation.depth.frames import DepthIntrinsics
from server.estimation.depth.render import Room, SensorFaults, render_depth

SEPARATIONS_MM = {"single": 0.0, "far": 1500.0, "middle": 800.0, "near": 500.0}  # centre to centre
STANDING = np.zeros(20)  # arms hanging, legs straight


@dataclass(frozen=True)
class WalkScene:
    case: str = "far"
    frames: int = 100
    fps: float = 15.0
    period_s: float = 8.0  # there and back
    intrinsics: DepthIntrinsics = DepthIntrinsics.default()
    room: Room = Room(wall_z=6.0)
    seed: int = 0

    @property
    def people(self) -> int:
        return 1 if self.case == "single" else 2

    def positions(self, i: int) -> np.ndarray:
        """True floor positions (people, 2) in the region's mm (x across from its centre, z)."""
        phase = 2 * np.pi * i / self.fps / self.period_s
        z = 3100 + 900 * np.cos(phase)
        sep = SEPARATIONS_MM[self.case]
        xs = [300 * np.sin(phase)] if self.people == 1 else [-sep / 2, sep / 2]
        # the second walker is a little behind the first, as pairs walk
        return np.array([[x, z + 150 * k] for k, x in enumerate(xs)])

    def background(self) -> np.ndarray:
        return render_depth(self.intrinsics, [], self.room, SensorFaults(), np.random.default_rng(self.seed + 7))[0]

    def render(self) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(depth image, true floor positions in mm with x from the region's centre) per frame."""
        rng = np.random.default_rng(self.seed)
        shapes = [BodyShape(), BodyShape().scaled(0.92)]
        for i in range(self.frames):
            pos = self.positions(i)
            bodies = []
            for k, (x, z) in enumerate(pos):
                shape = shapes[k]
                shoulder_above_floor = shape.torso + shape.thigh + shape.shank + shape.radius("shank")
                swing = 0.25 * np.sin(2 * np.pi * i / self.fps + k)
                q = STANDING.copy()
                q[1], q[5], q[13], q[17] = swing, -swing, -swing, swing
                bodies.append((shape, q, np.array([x / 1000, self.room.floor_y - shoulder_above_floor, z / 1000])))
            depth, _ = render_depth(self.intrinsics, bodies, self.room, SensorFaults(), rng)
            yield depth, pos
