"""A generated visit: the play area empty, then one person walks in, lingers, and walks away.

The scene the platform's watcher is for (issue 20): someone passing who stops in front of the big
screen long enough to be "interested" and then leaves. It starts empty so that a foreground model
can learn the background from its first frames, as it would from a real camera.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from server.estimation.depth.body import BodyShape
from server.estimation.depth.frames import DepthIntrinsics
from server.estimation.depth.render import Room, SensorFaults, render_depth
from server.estimation.people.scenes import STANDING


@dataclass(frozen=True)
class VisitScene:
    fps: float = 15.0
    empty_s: float = 1.0  # nobody there: the background
    walk_s: float = 1.5  # walking in from the side, and later out on the other
    linger_s: float = 4.0
    gone_s: float = 1.0  # empty again at the end
    distance_m: float = 3.0
    side_m: float = 2.4  # where the walk starts and ends, across from the camera's axis
    intrinsics: DepthIntrinsics = DepthIntrinsics.default()
    room: Room = Room(wall_z=6.0)
    seed: int = 0

    @property
    def frames(self) -> int:
        return int(round((self.empty_s + 2 * self.walk_s + self.linger_s + self.gone_s) * self.fps))

    def position(self, i: int) -> float | None:
        """The visitor's x across (metres) in frame i, None while nobody is there."""
        t = i / self.fps - self.empty_s
        if t < 0:
            return None
        if t < self.walk_s:
            return self.side_m * (1 - t / self.walk_s)
        t -= self.walk_s
        if t < self.linger_s:
            return 0.0
        t -= self.linger_s
        if t < self.walk_s:
            return -self.side_m * t / self.walk_s
        return None

    def background(self) -> np.ndarray:
        return render_depth(self.intrinsics, [], self.room, SensorFaults(), np.random.default_rng(self.seed + 7))[0]

    def render(self) -> Iterator[np.ndarray]:
        """The depth image of every frame."""
        rng = np.random.default_rng(self.seed)
        shape = BodyShape()
        above_floor = shape.torso + shape.thigh + shape.shank + shape.radius("shank")
        for i in range(self.frames):
            x = self.position(i)
            bodies = []
            if x is not None:
                swing = 0.25 * np.sin(2 * np.pi * i / self.fps)
                q = STANDING.copy()
                q[1], q[5] = swing, -swing
                bodies.append((shape, q, np.array([x, self.room.floor_y - above_floor, self.distance_m])))
            yield render_depth(self.intrinsics, bodies, self.room, SensorFaults(), rng)[0]
