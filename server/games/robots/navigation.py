"""Driving one ball to a point on the court: camera -> tracker -> fuzzy heading -> driver.

The ball's heading offset (robot frame -> court frame) comes from aiming; it drifts, so while the
ball rolls straight the offset is re-estimated from the direction the camera sees it move. Each
control step measures theta = angle from the ball's direction of motion to the target, feeds
theta and its change to the fuzzy controller and adds the shift to the commanded heading. Speed is
proportional to the remaining distance (clipped), lowered while the heading is far off, and the
ball is told to stop once it is within `arrive_m`; the loop then waits for it to settle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from server.games.robots.camera import Frame
from server.games.robots.driver import LinkState, RobotDriver
from server.games.robots.fuzzy import FuzzyHeadingController
from server.games.robots.tracker import BallTracker, Track


def wrap(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass
class NavigatorParams:
    px_per_m: float = 200.0
    arrive_m: float = 0.02
    gain: float = 1.2  # m/s per m of remaining distance
    min_speed: float = 0.06
    max_speed: float = 0.6
    moving_mps: float = 0.08  # above this the direction of motion is measurable
    offset_gain: float = 0.15  # drift tracking while rolling straight


@dataclass
class NavCommand:
    speed: float
    heading: float  # robot frame, radians
    arrived: bool


@dataclass
class BallNavigator:
    """Per-ball heading state of the fuzzy control loop."""

    heading_offset: float  # court angle of the robot's heading 0 (from aiming)
    params: NavigatorParams = field(default_factory=NavigatorParams)
    controller: FuzzyHeadingController = field(default_factory=FuzzyHeadingController)
    _command: float | None = None
    _theta: float | None = None

    def step(self, position_px: np.ndarray, velocity_px_s: np.ndarray, target_px: np.ndarray) -> NavCommand:
        p = self.params
        delta = (np.asarray(target_px, float) - np.asarray(position_px, float)) / p.px_per_m
        distance = float(np.hypot(*delta))
        command = self._command if self._command is not None else 0.0
        if distance < p.arrive_m:
            self._theta = None
            return NavCommand(0.0, command, True)
        to_target = math.atan2(delta[1], delta[0])
        velocity = np.asarray(velocity_px_s, float) / p.px_per_m
        moving = float(np.hypot(*velocity)) > p.moving_mps
        if self._command is None:  # first step: aim straight with the calibrated offset
            command = to_target - self.heading_offset
        if moving:
            motion = math.atan2(velocity[1], velocity[0])
            believed = command + self.heading_offset
            if abs(wrap(motion - believed)) < math.radians(20):  # rolling straight
                self.heading_offset += p.offset_gain * wrap(motion - believed)
        else:
            motion = command + self.heading_offset
        theta = math.degrees(wrap(to_target - motion))
        d_theta = 0.0 if self._theta is None else theta - self._theta
        self._theta = theta
        command = wrap(command + math.radians(float(self.controller.shift(theta, d_theta))))
        self._command = command
        speed = float(np.clip(p.gain * distance, p.min_speed, p.max_speed))
        speed *= max(math.cos(math.radians(theta)), 0.25)
        return NavCommand(speed, command, False)


@dataclass(frozen=True)
class DriveResult:
    reached: bool
    position_px: tuple[float, float] | None
    reason: str  # arrived | timeout | robot_unresponsive | ball_lost


def drive_to(
    next_frame: Callable[[], Frame],
    tracker: BallTracker,
    driver: RobotDriver,
    robot: str,
    track_id: int,
    navigator: BallNavigator,
    target_px: np.ndarray,
    timeout_s: float = 15.0,
    control_every: int = 2,
    settle_s: float = 0.6,
) -> DriveResult:
    """Closed loop until the ball stops at the target (or fails); frames drive the clock."""
    start: float | None = None
    arrived_at: float | None = None
    last: Track | None = None
    frame_index = 0
    while True:
        frame = next_frame()
        out = tracker.update(frame)
        start = frame.timestamp if start is None else start
        track = next((t for t in out.tracks if t.id == track_id), None)
        if track is None:
            driver.stop(robot)
            return DriveResult(False, None, "ball_lost")
        last = track
        if frame.timestamp - start > timeout_s:
            driver.stop(robot)
            return DriveResult(False, (last.x, last.y), "timeout")
        if arrived_at is not None:
            if frame.timestamp - arrived_at >= settle_s:
                return DriveResult(True, (last.x, last.y), "arrived")
            frame_index += 1
            continue
        if frame_index % control_every == 0:
            cmd = navigator.step(np.array([track.x, track.y]), np.array([track.vx, track.vy]), target_px)
            if cmd.arrived:
                driver.stop(robot)
                arrived_at = frame.timestamp
            else:
                driver.roll(robot, cmd.speed, cmd.heading)
            if driver.link(robot) == LinkState.UNRESPONSIVE:
                return DriveResult(False, (last.x, last.y), "robot_unresponsive")
        frame_index += 1
