"""Heading calibration ("aiming") of each ball from the camera, which also identifies the ball.

A Sphero's heading 0 points wherever its gyro woke up; the camera does not know which blob is
which robot either. Aiming answers both: with every ball at rest, robot k rolls slowly at its own
heading 0; the one track that moves is robot k's, and the court angle of its motion over the last
part of the roll (after the ball has turned onto its heading) is robot k's heading offset.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from server.games.robots.camera import Frame
from server.games.robots.driver import LinkState, RobotDriver
from server.games.robots.tracker import BallTracker


@dataclass(frozen=True)
class AimResult:
    robot: str
    ok: bool
    track_id: int | None = None
    heading_offset: float | None = None  # court angle of robot heading 0, radians
    reason: str = "ok"  # ok | robot_unresponsive | robot_not_seen | ambiguous


@dataclass
class AimingParams:
    speed: float = 0.3  # m/s
    roll_s: float = 1.0
    measure_share: float = 0.4  # last share of the roll whose motion gives the heading
    settle_s: float = 0.5
    min_move_px: float = 15.0


def aim(
    robot: str,
    next_frame: Callable[[], Frame],
    tracker: BallTracker,
    driver: RobotDriver,
    params: AimingParams | None = None,
) -> AimResult:
    """Roll `robot` briefly and find which track moved and in which court direction."""
    p = params or AimingParams()
    _run(next_frame, tracker, p.settle_s)
    driver.roll(robot, p.speed, 0.0)
    if driver.link(robot) == LinkState.UNRESPONSIVE:
        return AimResult(robot, False, reason="robot_unresponsive")
    history = _run(next_frame, tracker, p.roll_s)
    driver.stop(robot)
    _run(next_frame, tracker, p.settle_s)
    if not history:
        return AimResult(robot, False, reason="robot_not_seen")
    first, last = history[0], history[-1]
    mid = history[min(len(history) - 1, int(len(history) * (1 - p.measure_share)))]
    common = sorted(set(first) & set(last) & set(mid))
    moved = [i for i in common if np.linalg.norm(last[i] - first[i]) > p.min_move_px]
    if not moved:
        return AimResult(robot, False, reason="robot_not_seen")
    if len(moved) > 1:
        return AimResult(robot, False, reason="ambiguous")
    k = moved[0]
    d = last[k] - mid[k]
    return AimResult(robot, True, k, math.atan2(d[1], d[0]))


def _run(next_frame: Callable[[], Frame], tracker: BallTracker, seconds: float) -> list[dict[int, np.ndarray]]:
    """Feed frames for `seconds`; per frame, the positions of the tracks seen."""
    history: list[dict[int, np.ndarray]] = []
    start: float | None = None
    while True:
        frame = next_frame()
        start = frame.timestamp if start is None else start
        out = tracker.update(frame)
        history.append({t.id: np.array([t.x, t.y]) for t in out.tracks if t.seen})
        if frame.timestamp - start >= seconds:
            return history
