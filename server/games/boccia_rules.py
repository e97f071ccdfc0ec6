"""Boccia rules without hardware: turns and points per end, the match, and the throw gesture.

Pure functions and small state objects; the room feeds them positions measured by the tracker
(metres, court frame) and arm angles estimated from the cameras, and gets back who throws next,
the points of an end and the roll command of a throw.

Rules (after BISFed, simplified for robot balls, see docs/boccia.md): the side starting the end
throws the jack, then its first ball; the other side throws next; from then on the side that is
not closest to the jack throws, until it is closest or has no balls left; when one side has no
balls left the other throws the rest. Balls off the court are dead. If the closest balls of the
two sides are equidistant (within `tie_m`), the side that threw last throws again. Scoring: the
side closest to the jack gets one point per ball closer than the opponent's closest ball; if the
closest balls are equidistant, each side gets one point per equidistant ball. The starting side
alternates between ends; the match is won on total points (a draw needs a tie-break end).

Throw gesture: arm angles (frames x 2 arms (left, right) x theta1..theta4, radians, SPEC §2).
The throwing arm is the one whose theta2 (forward swing) reaches the highest forward angular
velocity; strength is that peak velocity scaled into [0, 1]; aim is the sideways change of
theta3 over the swing, positive to the player's left for both arms (theta3 is mirrored on the
right arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

import numpy as np


class Side(StrEnum):
    RED = "red"
    BLUE = "blue"

    @property
    def other(self) -> Side:
        return Side.BLUE if self is Side.RED else Side.RED


FACING = 0.0  # the players sit at the court's left edge and throw towards +x (court frame)


def side_of(ball: str) -> Side | None:
    """The side a ball belongs to ("red2": red); the jack: None."""
    return None if ball == "jack" else Side(ball.rstrip("0123456789"))


Point = tuple[float, float]


@dataclass(frozen=True)
class PlacedBall:
    side: Side
    position: Point
    on_court: bool = True


@dataclass(frozen=True)
class Layout:
    """Where everything lies after a throw (as measured); balls = every ball thrown so far."""

    jack: Point | None
    balls: tuple[PlacedBall, ...] = ()
    jack_on_court: bool = True


@dataclass(frozen=True)
class EndScore:
    side: Side | None  # None: no points, or both sides scored on a tie
    points: dict[Side, int]


@dataclass(frozen=True)
class Turn:
    side: Side
    jack: bool  # True: this throw is the jack


@dataclass
class BocciaEnd:
    starting: Side
    balls_per_side: int = 3
    tie_m: float = 0.005
    thrown: dict[Side, int] = field(default_factory=lambda: {Side.RED: 0, Side.BLUE: 0})
    layout: Layout = field(default_factory=lambda: Layout(None))
    jack_thrown: bool = False
    last_side: Side | None = None

    def __post_init__(self) -> None:
        if self.balls_per_side < 1:
            raise ValueError("balls_per_side must be >= 1")

    def next_turn(self) -> Turn | None:
        """Who throws next, or None when the end is over."""
        if not self.jack_thrown:
            return Turn(self.starting, True)
        left = {s: self.balls_per_side - self.thrown[s] for s in Side}
        if left[Side.RED] == 0 and left[Side.BLUE] == 0:
            return None
        if self.thrown[self.starting] == 0:
            return Turn(self.starting, False)
        if self.thrown[self.starting.other] == 0:
            return Turn(self.starting.other, False)
        for s in Side:
            if left[s] == 0:
                return Turn(s.other, False)
        closest = self._closest()
        if closest is None:  # no live ball on either side: alternate
            assert self.last_side is not None
            return Turn(self.last_side.other, False)
        if closest == "tie":
            assert self.last_side is not None
            return Turn(self.last_side, False)
        assert isinstance(closest, Side)
        return Turn(closest.other, False)

    def record(self, layout: Layout) -> None:
        """Register the throw just made by `next_turn()` and the positions measured after it."""
        turn = self.next_turn()
        if turn is None:
            raise ValueError("the end is over: no throw expected")
        if turn.jack:
            if layout.jack is None:
                raise ValueError("the jack throw must report the jack's position")
            self.jack_thrown = True
        else:
            if len(layout.balls) != sum(self.thrown.values()) + 1:
                raise ValueError("layout must list every ball thrown so far, the new one last")
            if layout.balls[-1].side != turn.side:
                raise ValueError(f"{turn.side} was to throw, not {layout.balls[-1].side}")
            self.thrown[turn.side] += 1
        self.last_side = turn.side
        self.layout = layout

    def _distances(self) -> dict[Side, list[float]]:
        out: dict[Side, list[float]] = {Side.RED: [], Side.BLUE: []}
        jack = self.layout.jack
        if jack is None or not self.layout.jack_on_court:
            return out
        for b in self.layout.balls:
            if b.on_court:
                out[b.side].append(math.dist(b.position, jack))
        return {s: sorted(d) for s, d in out.items()}

    def _closest(self) -> Side | Literal["tie"] | None:
        d = self._distances()
        red = d[Side.RED][0] if d[Side.RED] else math.inf
        blue = d[Side.BLUE][0] if d[Side.BLUE] else math.inf
        if math.isinf(red) and math.isinf(blue):
            return None
        if abs(red - blue) <= self.tie_m:
            return "tie"
        return Side.RED if red < blue else Side.BLUE

    def score(self) -> EndScore:
        """Points of the end as the balls lie now."""
        d = self._distances()
        points = {Side.RED: 0, Side.BLUE: 0}
        closest = self._closest()
        if closest is None:
            return EndScore(None, points)
        if closest == "tie":
            best = min(d[Side.RED][0], d[Side.BLUE][0])
            for s in Side:
                points[s] = sum(1 for x in d[s] if x <= best + self.tie_m)
            return EndScore(None, points)
        assert isinstance(closest, Side)
        rival = d[closest.other][0] if d[closest.other] else math.inf
        points[closest] = sum(1 for x in d[closest] if x < rival - self.tie_m)
        return EndScore(closest, points)


@dataclass
class BocciaMatch:
    ends: int = 4
    balls_per_side: int = 3
    first: Side = Side.RED
    results: list[EndScore] = field(default_factory=list)

    def new_end(self) -> BocciaEnd:
        """The next end; the starting side alternates."""
        if self.finished:
            raise ValueError("the match is over")
        starting = self.first if len(self.results) % 2 == 0 else self.first.other
        return BocciaEnd(starting, self.balls_per_side)

    def finish_end(self, end: BocciaEnd) -> EndScore:
        if end.next_turn() is not None:
            raise ValueError("the end is not over yet")
        score = end.score()
        self.results.append(score)
        return score

    @property
    def finished(self) -> bool:
        return len(self.results) >= self.ends

    def totals(self) -> dict[Side, int]:
        return {s: sum(r.points[s] for r in self.results) for s in Side}

    def winner(self) -> Side | None:
        """None while running or on a draw."""
        if not self.finished:
            return None
        t = self.totals()
        if t[Side.RED] == t[Side.BLUE]:
            return None
        return Side.RED if t[Side.RED] > t[Side.BLUE] else Side.BLUE


@dataclass(frozen=True)
class ThrowParams:
    min_peak_rad_s: float = 1.5  # slower swings are not throws
    max_peak_rad_s: float = 8.0  # full strength
    min_swing_rad: float = 0.5  # forward travel of theta2 needed
    aim_gain: float = 1.0
    max_aim_rad: float = math.radians(40)
    min_distance_m: float = 0.3
    max_distance_m: float = 2.6
    min_speed: float = 0.3
    max_speed: float = 1.2

    def peak_for(self, strength: float) -> float:
        """The swing's peak angular velocity (rad/s) that `throw_from_arm_angles` reads as `strength`."""
        return self.min_peak_rad_s + min(max(strength, 0.0), 1.0) * (self.max_peak_rad_s - self.min_peak_rad_s)


@dataclass(frozen=True)
class Throw:
    arm: str  # left | right
    strength: float  # [0, 1]
    aim: float  # radians, positive to the player's left
    release_s: float


@dataclass(frozen=True)
class RollCommand:
    speed: float  # m/s
    heading: float  # court frame, radians (image frame: y down, clockwise from above)
    distance: float  # metres to roll

    def target(self, start: Point) -> Point:
        return (start[0] + self.distance * math.cos(self.heading), start[1] + self.distance * math.sin(self.heading))


def throw_from_arm_angles(angles: np.ndarray, times: np.ndarray, params: ThrowParams | None = None) -> Throw | None:
    """The throw in a window of arm angles (T, 2, 4), or None if nobody threw."""
    p = params or ThrowParams()
    angles, times = np.asarray(angles, float), np.asarray(times, float)
    if angles.ndim != 3 or angles.shape[1:] != (2, 4) or len(times) != len(angles):
        raise ValueError("angles must be (frames, 2 arms, 4 angles) with one time per frame")
    if len(times) < 3 or np.any(np.diff(times) <= 0) or not np.all(np.isfinite(angles)):
        raise ValueError("need >= 3 frames, increasing times and finite angles")
    theta2 = angles[:, :, 1]
    velocity = np.gradient(theta2, times, axis=0)  # (T, 2)
    frame, arm = np.unravel_index(int(np.argmax(velocity)), velocity.shape)
    peak = float(velocity[frame, arm])
    start = int(np.argmin(theta2[: frame + 1, arm]))  # the back-swing's end
    if peak < p.min_peak_rad_s or theta2[frame:, arm].max() - theta2[start, arm] < p.min_swing_rad:
        return None
    strength = (peak - p.min_peak_rad_s) / (p.max_peak_rad_s - p.min_peak_rad_s)
    sideways = float(angles[frame, arm, 2] - angles[start, arm, 2])
    aim = float(np.clip(p.aim_gain * sideways, -p.max_aim_rad, p.max_aim_rad))
    return Throw("left" if arm == 0 else "right", float(np.clip(strength, 0.0, 1.0)), aim, float(times[frame]))


def roll_for_throw(throw: Throw, facing: float, params: ThrowParams | None = None) -> RollCommand:
    """Turn a throw into a roll from a player facing `facing` (court angle, radians)."""
    p = params or ThrowParams()
    s = throw.strength
    heading = (facing - throw.aim + math.pi) % (2 * math.pi) - math.pi  # left = anticlockwise
    return RollCommand(
        p.min_speed + s * (p.max_speed - p.min_speed),
        heading,
        p.min_distance_m + s * (p.max_distance_m - p.min_distance_m),
    )
