"""The robot-ball driver interface the game and the controllers talk to.

Two implementations stand behind it: `SpheroDriver` (real balls over Bluetooth LE) and
`SimulatedDriver` (the physics world). Headings are in the robot's own frame, in radians, growing
clockwise seen from above (as Sphero's compass heading does, and as image angles with y down do);
speeds in m/s. Every command reports whether the ball acknowledged it; the shared bookkeeping here
turns missing acknowledgements into a link state and into events for the display, so a ball that
stops answering is noticed the first time it fails and again when it recovers.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import StrEnum


class LinkState(StrEnum):
    CONNECTED = "connected"
    UNRESPONSIVE = "unresponsive"  # commands are no longer acknowledged


@dataclass(frozen=True)
class DriverEvent:
    code: str  # robot_unresponsive | robot_recovered
    robot: str
    message: str  # English; `code` is the translation key


class RobotDriver(ABC):
    """Drive several balls by name; subclasses implement `_send`."""

    max_speed: float = 2.0  # m/s at full power (thesis: speed range [0, 2])

    def __init__(self, robots: list[str]) -> None:
        if len(set(robots)) != len(robots) or not robots:
            raise ValueError("robot names must be unique and at least one")
        self.robots = tuple(robots)
        self._links = dict.fromkeys(self.robots, LinkState.CONNECTED)
        self._events: list[DriverEvent] = []
        self._last_heading = dict.fromkeys(self.robots, 0.0)

    def roll(self, robot: str, speed: float, heading: float) -> bool:
        """Roll at `speed` m/s towards `heading` (robot frame, radians); False if not acked."""
        self._check(robot)
        if speed < 0:
            raise ValueError("speed must be >= 0; turn the heading round instead")
        self._last_heading[robot] = heading
        return self._track(robot, self._send(robot, "roll", min(speed, self.max_speed), heading))

    def stop(self, robot: str) -> bool:
        self._check(robot)
        return self._track(robot, self._send(robot, "stop", 0.0, self._last_heading[robot]))

    def ping(self, robot: str) -> bool:
        """Probe the link without moving the ball (call it periodically for idle balls)."""
        self._check(robot)
        return self._track(robot, self._send(robot, "ping", 0.0, 0.0))

    def link(self, robot: str) -> LinkState:
        self._check(robot)
        return self._links[robot]

    def drain_events(self) -> list[DriverEvent]:
        events, self._events = self._events, []
        return events

    def close(self) -> None:
        """Stop every ball; subclasses also release their links."""
        for robot in self.robots:
            self.stop(robot)

    @abstractmethod
    def _send(self, robot: str, op: str, speed: float, heading: float) -> bool:
        """Deliver one command (`roll`, `stop`, `ping`); True when the ball acknowledged it."""

    def _check(self, robot: str) -> None:
        if robot not in self._links:
            raise KeyError(f"unknown robot {robot!r}; known: {', '.join(self.robots)}")

    def _track(self, robot: str, acked: bool) -> bool:
        before = self._links[robot]
        now = LinkState.CONNECTED if acked else LinkState.UNRESPONSIVE
        if before != now:
            self._links[robot] = now
            if now == LinkState.UNRESPONSIVE:
                self._events.append(
                    DriverEvent("robot_unresponsive", robot, f"Ball {robot} stopped answering over Bluetooth.")
                )
            else:
                self._events.append(DriverEvent("robot_recovered", robot, f"Ball {robot} answers again."))
        return acked
