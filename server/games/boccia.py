"""Boccia with robot balls (thesis §5.2): throws are arm swings, Sphero balls roll where they go.

The room owns a `RobotCourt` (simulated by default, real Spheros and an IR camera when injected)
and ticks it with its own tick, in every phase, so the camera's and the balls' status is always
current. A match is one engine round of `ends` ends. Each end: the balls drive to their home spots
on the throwing line (`setup`), then the side whose turn it is (`BocciaEnd.next_turn`) throws — its
player's arm-angle history goes through `throw_from_arm_angles`, the throw becomes a roll
(`roll_for_throw`) that the court drives — and once every ball has stopped, the tracker's positions
are the end's new layout. A jack that left the court is driven back to the cross. The room pauses
(and says why) while the camera is frozen or dark, or while no ball of the throwing side can be
driven; a ball that stays silent for `robot_wait_s` is forfeited so the game goes on. Throws and
ends become `BocciaThrowOutcome` / `BocciaEndOutcome` records (`_game_records`).
Snapshot and events: docs/boccia.md ("Room snapshot").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from server.games.boccia_rules import (
    FACING,
    BocciaEnd,
    BocciaMatch,
    EndScore,
    Layout,
    PlacedBall,
    Side,
    Throw,
    ThrowParams,
    roll_for_throw,
    side_of,
    throw_from_arm_angles,
)
from server.games.boccia_view import game_state
from server.games.court_worker import CourtWorker, aim_balls
from server.games.engine import GameConfigError, GameRoom, Phase, Seat
from server.games.pose_hold import HoldConfig
from server.games.robots.aiming import AimResult
from server.games.robots.camera import Frame
from server.games.robots.court import BallState, CourtEvent, CourtSnapshot, RobotCourt
from server.games.robots.driver import LinkState
from server.games.robots.sim_driver import SimulatedCourt, SimulatedDriver
from server.games.robots.world import CourtWorld
from server.protocol.game_state import BocciaState
from server.protocol.records import BocciaEndOutcome, BocciaThrowOutcome, Outcome

HOME_X_M = 0.3  # the throwing line: where the balls wait for their throw
OUT_MARGIN_M = 0.05  # a throw that leaves the court stops this far beyond its edge (in view)
REST_MPS = 0.03  # a ball slower than this is at rest …
SETTLE_S = 0.5  # … and every ball must be at rest this long before the layout is measured
LOST_S = 1.0  # a rolling ball out of sight this long has stopped somewhere unseen (dead)
UNSEEN_S = 3.0  # once all is still, a ball in play the camera does not see is waited for this long, then dead
ROLL_TIMEOUT_S = 30.0  # a roll (or putting the jack back) given up after this long
SETUP_TIMEOUT_S = 40.0  # driving every ball home before an end
THROW_WINDOW_S = 2.5  # arm-angle history searched for a swing
RELEASE_GRACE_S = 0.2  # a swing counts once its peak is this far in the past
RECALIBRATE_S = 10.0  # a ball that failed aiming is aimed again this often while it is needed
COURT_CODES = frozenset(
    {
        "ball_off_court",
        "ball_on_court",
        "balls_merged",
        "balls_separated",
        "ball_lost",
        "ball_found",
        "robot_unresponsive",
        "robot_recovered",
        "camera_frozen",
        "camera_dark",
        "camera_recovered",
        "goal_failed",
    }
)
GOAL_DONE = frozenset({"ball_arrived", "goal_failed", "robot_unresponsive"})


@dataclass(frozen=True)
class BocciaSettings:
    ends: int = 4
    balls_per_side: int = 3
    robot_wait_s: float = 60.0  # a needed ball silent (or unseen) this long is forfeited
    end_result_s: float = 6.0  # the end's points stay on the screen this long

    def validate(self) -> BocciaSettings:
        if not (isinstance(self.ends, int) and 1 <= self.ends <= 12):
            raise GameConfigError("game.error.boccia_ends", f"{self.ends!r} ends; allowed 1..12")
        if not (isinstance(self.balls_per_side, int) and 1 <= self.balls_per_side <= 6):
            raise GameConfigError("game.error.boccia_balls", f"{self.balls_per_side!r} balls per side; allowed 1..6")
        for name in ("robot_wait_s", "end_result_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 <= value <= 600):
                raise GameConfigError("game.error.timing", f"{name}={value!r}; allowed 0..600 s")
        return self


def ball_names(balls_per_side: int) -> list[str]:
    """The robot names the room expects: the jack, then red1.., then blue1.."""
    return ["jack"] + [f"{side}{k}" for side in Side for k in range(1, balls_per_side + 1)]


def simulated_court(balls_per_side: int, seed: int = 0, real_time: bool = False) -> tuple[RobotCourt, SimulatedCourt]:
    """A court of simulated Spheros named as the room expects, scattered apart for aiming. With
    `real_time` its camera delivers frames no faster than a real one (live sessions)."""
    names = ball_names(balls_per_side)
    sim = SimulatedCourt(CourtWorld(len(names), seed=seed))
    sim.driver = SimulatedDriver(sim.world, names)
    sim.world.scatter(edge_gap=0.3)
    return RobotCourt(_paced(sim.step, sim.fps) if real_time else sim.step, sim.driver), sim


def _paced(step: Callable[[], Frame], fps: float) -> Callable[[], Frame]:
    """`step` at most `fps` times a second of wall time, as a camera device delivers frames."""
    due: list[float] = []

    def next_frame() -> Frame:
        now = time.monotonic()
        if not due or now - due[0] > 1.0:  # more than a second behind: do not race to catch up
            due[:] = [now]
        elif due[0] > now:
            time.sleep(due[0] - now)
        due[0] += 1.0 / fps
        return step()

    return next_frame


@dataclass(frozen=True)
class BocciaThrowResult:
    """One thrown ball where it stopped (room seconds); distance None: dead (off the court)."""

    participant_id: int
    end_no: int
    throw_no: int
    ball: str
    distance_m: float | None
    at: float


@dataclass(frozen=True)
class BocciaEndResult:
    end_no: int
    winner_participant_id: int | None  # the player of the winning side's closest ball
    winner_side: str | None  # None: a tie
    points: int
    at: float


@dataclass
class _Turn:
    side: Side
    jack: bool
    seat: Seat
    robot: str | None = None


@dataclass
class _EndState:
    rules: BocciaEnd
    number: int
    order: list[str] = field(default_factory=list)  # thrown side balls, in throw order
    thrower: dict[str, Seat] = field(default_factory=dict)
    dead: set[str] = field(default_factory=set)
    jack_thrown: bool = False


class BocciaRoom(GameRoom):
    game = "boccia"
    state_model = BocciaState
    min_players = 1
    max_players = 4
    rounds = 1

    def __init__(
        self,
        settings: BocciaSettings | None = None,
        seed: int = 0,
        hold: HoldConfig | None = None,
        tick_hz: float = 30.0,
        court: RobotCourt | None = None,
        court_thread: bool = True,
        throw_params: ThrowParams | None = None,
    ):
        self.settings = (settings or BocciaSettings()).validate()
        super().__init__(seed, hold, tick_hz)
        self.sim: SimulatedCourt | None = None
        if court is None:
            court, self.sim = simulated_court(self.settings.balls_per_side, seed, real_time=court_thread)
        missing = set(ball_names(self.settings.balls_per_side)) - set(court.robots)
        if missing:
            raise GameConfigError("game.error.boccia_robots", f"the court lacks the robots {sorted(missing)}")
        self.court = court
        self.court_thread = court_thread  # False: the court is ticked inline, in step with the room (tests, CLI)
        self._worker: CourtWorker | None = None
        self.throw_params = throw_params or ThrowParams()
        self.names = ball_names(self.settings.balls_per_side)
        self.homes = self._homes()
        self.match = BocciaMatch(self.settings.ends, self.settings.balls_per_side)
        self.sides: dict[Side, list[Seat]] = {Side.RED: [], Side.BLUE: []}
        self.court_status = "calibrating"
        self.aimed: set[str] = set()
        self._retry_at = -math.inf
        self._calibrate_next: list[str] | None = None  # robots to aim (None: all) when idle
        self._recalibrate_at = -math.inf
        self.snap: CourtSnapshot | None = None
        self.balls: dict[str, BallState] = {}
        self.last_seen: dict[str, tuple[float, float]] = {}
        self.stage = "waiting"
        self.end: _EndState | None = None
        self.turn: _Turn | None = None
        self.paused_reason: str | None = None
        self.paused_robot: str | None = None
        self.last_throw: dict[str, Any] | None = None
        self._stage_t = 0.0  # seconds of unpaused play in the current stage
        self._rest_t = 0.0
        self._lost_t = 0.0
        self._wait_t = 0.0  # how long the game has waited for an unavailable ball
        self._goals: dict[str, tuple[tuple[float, float], float | None]] = {}
        self._halted = False
        self._homed: set[str] = set()  # balls sent home (or found home) in this end's set-up
        self._turn_since = 0.0
        self._scored: list[BocciaThrowResult | BocciaEndResult] = []

    # ---- the court -----------------------------------------------------------------------------
    def _homes(self) -> dict[str, tuple[float, float]]:
        _, y0, _, y1 = self.court.geometry.court_bounds
        mid, n = (y0 + y1) / 2, self.settings.balls_per_side
        gap = min(0.3, (mid - y0 - 0.1) / n)
        homes = {"jack": (HOME_X_M, mid)}
        for k in range(1, n + 1):
            homes[f"red{k}"] = (HOME_X_M, mid - gap * k)
            homes[f"blue{k}"] = (HOME_X_M, mid + gap * k)
        return homes

    @property
    def cross(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.court.geometry.court_bounds
        return (x0 + x1) / 2, (y0 + y1) / 2

    def throw_towards(self, robot: str, target: tuple[float, float]) -> tuple[float, float]:
        """(strength, aim) of the swing that sends `robot` from its home spot to `target`."""
        p, home = self.throw_params, self.homes[robot]
        distance = math.dist(home, target)
        heading = math.atan2(target[1] - home[1], target[0] - home[0])
        strength = (distance - p.min_distance_m) / (p.max_distance_m - p.min_distance_m)
        aim = (FACING - heading + math.pi) % (2 * math.pi) - math.pi
        return float(np.clip(strength, 0.0, 1.0)), aim

    def calibrate_court(self, robots: list[str] | None = None) -> None:
        """Aim the balls now (blocking; balls at rest and apart); the court is ready after."""
        self._aimed(aim_balls(self.court, robots or list(self.names)))

    def _aimed(self, results: list[AimResult] | None) -> None:
        if results is None:
            self.emit(
                "boccia_court_failed",
                None,
                robots=[{"robot": "all", "reason": "camera_fault"}],
                message="game.boccia.court_failed",
            )
            self._retry_at = self.clock + RECALIBRATE_S
            self._calibrate_next = self._calibrate_next or list(self.names)
            return
        failed = [{"robot": r.robot, "reason": r.reason} for r in results if not r.ok]
        self.aimed |= {r.robot for r in results if r.ok}
        if failed:
            self.emit("boccia_court_failed", None, robots=failed, message="game.boccia.court_failed")
        self.court_status = "ready"

    def _do(self, command: Callable[[], None]) -> None:
        """A court command: on the court's thread when it has one, else now."""
        if self._worker is not None:
            self._worker.call(command)
        else:
            command()

    def _court_tick(self, now: float) -> None:
        """The court's newest snapshot and events: from its thread, or ticked here (tests, tools)."""
        got = self._from_worker() if self.court_thread else None
        if self._calibrate_next is not None and now >= self._retry_at:
            robots, self._calibrate_next = self._calibrate_next, None
            self.court_status = "calibrating"
            if self._worker is not None:
                self._worker.aim(robots)
            else:
                self.calibrate_court(robots)
                return
        if self._worker is None:
            if self.court_status == "calibrating":
                self._calibrate_next = list(self.names)
                return
            snap = self.court.tick()
            got = snap, snap.events
        if got is not None and got[0] is not None:
            self._court_seen(got[0], got[1])

    def _from_worker(self) -> tuple[CourtSnapshot | None, list[CourtEvent]]:
        if self._worker is None:  # started by the first tick: a room made only to check options has none
            self._worker = CourtWorker(self.court)
            self._calibrate_next = list(self.names)
            self._worker.start()
        snap, events, aimed = self._worker.take()
        for results in aimed:
            self._aimed(results)
        return snap, events

    def _court_seen(self, snap: CourtSnapshot, events: list[CourtEvent]) -> None:
        self.snap = snap
        self.balls = {b.robot: b for b in snap.balls if b.robot is not None}
        for name, ball in self.balls.items():
            if ball.position is not None:
                self.last_seen[name] = ball.position
        for ev in events:
            if ev.code in GOAL_DONE:
                for robot in ev.subjects:
                    self._goals.pop(robot, None)
            if ev.code in COURT_CODES:
                self.emit(
                    "boccia_court",
                    None,
                    code=ev.code,
                    robots=list(ev.subjects),
                    robot=", ".join(ev.subjects),
                    message=f"game.boccia.court.{ev.code}",
                )
        engine_paused = self._paused or self._staff_paused
        if self.phase is Phase.PLAY and engine_paused and self._goals and not self._halted:
            self._do(self.court.halt)  # a staff or players' pause stops the balls; their goals resume after
            self._halted = True

    def _tick(self, now: float) -> None:
        self._court_tick(now)
        super()._tick(now)

    def dispose(self, now: float) -> None:
        super().dispose(now)
        if self._worker is not None:
            self._worker.stop()  # the balls stop, the camera is no longer read

    def _send(self, robot: str, target: tuple[float, float], speed: float | None = None) -> None:
        self._goals[robot] = (target, speed)
        self._do(lambda: self.court.send_to(robot, target, max_speed=speed))

    def _at_rest(self) -> bool:
        return all(math.hypot(*b.velocity) < REST_MPS for b in self.balls.values() if b.position is not None)

    def _playable(self, robot: str) -> str | None:
        """None if the court can drive `robot` now, else the reason it cannot."""
        ball = self.balls.get(robot)
        if robot not in self.aimed:
            return "ball_not_ready"
        if ball is None or ball.link == LinkState.UNRESPONSIVE:
            return "robot_unresponsive"
        if ball.position is None or not ball.seen:
            return "ball_not_seen"
        return None

    # ---- the match -----------------------------------------------------------------------------
    def _start_round(self, players: list[Seat], now: float) -> None:
        self.sides = self.sides_for(players)
        self.match = BocciaMatch(self.settings.ends, self.settings.balls_per_side)
        self._start_end()

    @staticmethod
    def sides_for(players: list[Seat]) -> dict[Side, list[Seat]]:
        """Red and blue alternate in slot order; one player alone plays both sides."""
        seats = sorted(players, key=lambda s: s.slot)
        return {Side.RED: seats[0::2], Side.BLUE: seats[1::2] or seats[:1]}

    def _start_end(self) -> None:
        rules = self.match.new_end()
        self.end = _EndState(rules, len(self.match.results) + 1)
        self.turn = None
        self._set_stage("setup")
        self._homed = set()
        self.emit(
            "boccia_end_started",
            None,
            end=self.end.number,
            starting=str(rules.starting),
            message="game.boccia.end_started",
        )

    def _set_stage(self, stage: str) -> None:
        self.stage, self._stage_t, self._rest_t, self._lost_t = stage, 0.0, 0.0, 0.0

    def _players(self, side: Side) -> list[Seat]:
        active = [s for s in self.sides[side] if not s.left]
        return active or self.participants()

    def _thrower(self, side: Side, jack: bool) -> Seat | None:
        players = self._players(side)
        if not players:
            return None
        assert self.end is not None
        k = self.end.number - 1 if jack else self.end.rules.thrown[side]
        return players[k % len(players)]

    def _ball_for(self, side: Side | None) -> tuple[str | None, str | None, str | None]:
        """(robot to throw, None) or (None, reason, robot) when none of the side's balls can roll."""
        assert self.end is not None
        if side is None:
            reason = self._playable("jack")
            return ("jack", None, None) if reason is None else (None, reason, "jack")
        left = [r for r in self.names if side_of(r) is side and r not in self.end.order]
        for robot in left:
            if self._playable(robot) is None:
                return robot, None, None
        return None, self._playable(left[0]), left[0]

    def _play_tick(self, dt: float, now: float) -> None:
        if self._halted:  # back from an engine pause: the balls go on to their goals
            self._halted = False
            for robot, (target, speed) in list(self._goals.items()):
                self._do(partial(self.court.send_to, robot, target, max_speed=speed))
            return
        reason = self._court_pause()
        if reason is None and self.stage == "throw":
            reason = self._throw_stage(dt, now)
        self._set_paused(reason, now)
        if reason is not None:
            return
        self._stage_t += dt
        self._rest_t = self._rest_t + dt if self._at_rest() else 0.0
        if self.stage == "setup":
            for robot in self.names:  # every ball that can drive goes home, once
                ball = self.balls.get(robot)
                if (
                    robot not in self._homed
                    and self._playable(robot) is None
                    and ball is not None
                    and ball.position is not None
                ):
                    self._homed.add(robot)
                    if math.dist(ball.position, self.homes[robot]) > 0.03:
                        self._send(robot, self.homes[robot])
            settled = not self._goals and self._rest_t >= SETTLE_S and self._stage_t >= 1.0
            if settled or self._stage_t > SETUP_TIMEOUT_S:
                self._stop_goals()
                self._next_turn(now)
        elif self.stage == "rolling":
            self._rolling(dt, now)
        elif self.stage == "replacing_jack":
            if (not self._goals and self._rest_t >= SETTLE_S) or self._stage_t > ROLL_TIMEOUT_S:
                self._stop_goals()
                self._jack_replaced(now)
        elif self.stage == "end_over" and self._stage_t >= self.settings.end_result_s:
            if self.match.finished:
                self._set_stage("over")
            else:
                self._start_end()

    def _court_pause(self) -> str | None:
        if self.court_status != "ready" or self.snap is None:
            return "court_calibrating"
        if self.snap.camera != "ok":
            return f"camera_{self.snap.camera}"
        if self.stage == "jack_off_court":
            jack = self.balls.get("jack")
            if jack is None or jack.position is None or not jack.on_court:
                self.paused_robot = "jack"
                return "jack_off_court"
            self._jack_replaced(self.clock)
        return None

    def _set_paused(self, reason: str | None, now: float) -> None:
        if reason == self.paused_reason:
            return
        if reason is None:
            self.emit("boccia_resumed", None, message="game.boccia.resumed")
            self.paused_robot = None
            self._turn_since = now  # a swing made while paused does not count
        else:
            robot = (
                self.paused_robot
                if reason in ("robot_unresponsive", "ball_not_seen", "ball_not_ready", "jack_off_court")
                else None
            )
            self.paused_robot = robot
            self.emit("boccia_paused", None, reason=reason, robot=robot, message=f"game.boccia.paused.{reason}")
        self.paused_reason = reason

    def _next_turn(self, now: float) -> None:
        assert self.end is not None
        turn = self.end.rules.next_turn()
        if turn is None:
            self._finish_end(now)
            return
        seat = self._thrower(turn.side, turn.jack)
        if seat is None:
            return
        self.turn = _Turn(turn.side, turn.jack, seat)
        self.turn.robot = self._ball_for(None if turn.jack else turn.side)[0]
        self._turn_since, self._wait_t = now, 0.0
        self._set_stage("throw")
        self.emit(
            "boccia_turn",
            seat.slot,
            side=str(turn.side),
            jack=turn.jack,
            name=seat.info.name,
            message="game.boccia.turn_jack" if turn.jack else "game.boccia.turn",
        )

    def _throw_stage(self, dt: float, now: float) -> str | None:
        """Wait for the thrower's swing; returns a pause reason while no ball can roll."""
        assert self.turn is not None and self.end is not None
        robot, reason, missing = self._ball_for(None if self.turn.jack else self.turn.side)
        self.turn.robot = robot  # the ball that will roll (another of the side's if one cannot); None: none can
        if robot is None:
            assert missing is not None  # _ball_for names the ball that cannot roll
            self._wait_t += dt
            if missing != "jack" and self._wait_t >= self.settings.robot_wait_s:
                self._forfeit(missing, now)
                return None
            if reason == "ball_not_ready" and now >= self._recalibrate_at:
                self._recalibrate_at = now + RECALIBRATE_S
                self._calibrate_next = [missing]
            self.paused_robot = missing
            return reason
        self._wait_t = 0.0
        throw = self._swing(self.turn.seat, now)
        if throw is not None:
            self._throw(robot, throw, now)
        return None

    def _swing(self, seat: Seat, now: float) -> Throw | None:
        since = max(self._turn_since, now - THROW_WINDOW_S)
        samples, last = [], -math.inf
        for s in seat.samples:
            if s.t >= since and s.t > last:
                samples.append(s)
                last = s.t
        if len(samples) < 6:
            return None
        times = np.array([s.t for s in samples])
        throw = throw_from_arm_angles(np.stack([s.angles for s in samples]), times, self.throw_params)
        if throw is None or throw.release_s > times[-1] - RELEASE_GRACE_S:
            return None
        return throw

    def _throw(self, robot: str, throw: Throw, now: float) -> None:
        assert self.turn is not None and self.end is not None
        cmd = roll_for_throw(throw, FACING, self.throw_params)
        target = self._clip(self.homes[robot], cmd.heading, cmd.distance)
        self._send(robot, target, cmd.speed)
        side = None if self.turn.jack else self.turn.side
        if side is None:
            self.end.jack_thrown = True
        else:
            self.end.order.append(robot)
            self.end.thrower[robot] = self.turn.seat
        seat = self.turn.seat
        self.last_throw = {
            "robot": robot,
            "side": str(self.turn.side),
            "slot": seat.slot,
            "participant": seat.info.name,
            "jack": self.turn.jack,
            "strength": round(throw.strength, 3),
            "aim_deg": round(math.degrees(throw.aim), 1),
            "distance_m": None,
            "dead": False,
        }
        self.emit(
            "boccia_throw",
            seat.slot,
            robot=robot,
            side=str(self.turn.side),
            jack=self.turn.jack,
            strength=throw.strength,
            aim_deg=math.degrees(throw.aim),
            arm=throw.arm,
            name=seat.info.name,
            message="game.boccia.throw",
        )
        self._set_stage("rolling")

    def _clip(self, start: tuple[float, float], heading: float, distance: float) -> tuple[float, float]:
        """The roll's end point, shortened so the ball stops just beyond the court's edge."""
        x0, y0, x1, y1 = self.court.geometry.court_bounds
        lo, hi = (x0 - OUT_MARGIN_M, y0 - OUT_MARGIN_M), (x1 + OUT_MARGIN_M, y1 + OUT_MARGIN_M)
        d = (math.cos(heading), math.sin(heading))
        for axis in (0, 1):
            if abs(d[axis]) > 1e-9:
                bound = hi[axis] if d[axis] > 0 else lo[axis]
                distance = min(distance, max(0.0, (bound - start[axis]) / d[axis]))
        return start[0] + distance * d[0], start[1] + distance * d[1]

    def _rolling(self, dt: float, now: float) -> None:
        assert self.turn is not None and self.turn.robot is not None and self.end is not None
        robot = self.turn.robot
        ball = self.balls.get(robot)
        self._lost_t = self._lost_t + dt if ball is None or ball.position is None else 0.0
        if robot in self._goals and (self._lost_t >= LOST_S or self._stage_t > ROLL_TIMEOUT_S):
            self._stop_goals()
        if robot not in self._goals and self._rest_t >= SETTLE_S:
            unseen = [r for r in ["jack", *self.end.order] if r not in self.end.dead and not self._seen(r)]
            if not unseen or self._rest_t >= SETTLE_S + UNSEEN_S:
                self._measure(now)

    def _seen(self, robot: str) -> bool:
        ball = self.balls.get(robot)
        return ball is not None and ball.position is not None and ball.seen

    def _stop_goals(self) -> None:
        for robot in list(self._goals):
            self._do(partial(self.court.halt, robot))
        self._goals.clear()

    def _layout(self) -> Layout:
        assert self.end is not None
        jack = self.balls.get("jack")
        jack_pos = jack.position if jack is not None and jack.position is not None else self.last_seen.get("jack")
        jack_on = self._seen("jack") and jack is not None and jack.on_court
        placed = []
        for robot in self.end.order:
            ball = self.balls.get(robot)
            if robot not in self.end.dead and not (self._seen(robot) and ball is not None and ball.on_court):
                self.end.dead.add(robot)  # off the court (or out of sight) once: dead for this end
                if self.turn is None or robot != self.turn.robot:  # knocked out by another ball, or a foot
                    self.emit(
                        "boccia_ball_out", None, robot=robot, seen=self._seen(robot), message="game.boccia.ball_out"
                    )
            side = side_of(robot)
            assert side is not None
            pos = (
                ball.position
                if ball is not None and ball.position is not None
                else self.last_seen.get(robot, self.homes[robot])
            )
            placed.append(PlacedBall(side, pos, robot not in self.end.dead))
        return Layout(jack_pos or self.cross, tuple(placed), jack_on)

    def distance(self, robot: str, live: bool = False) -> float | None:
        """Distance of a thrown ball to the jack: as measured after the last throw, or (`live`) now."""
        assert self.end is not None
        layout = self.end.rules.layout
        if robot in self.end.dead or layout.jack is None or not layout.jack_on_court:
            return None
        if not live:
            ball = next((b for r, b in zip(self.end.order, layout.balls, strict=False) if r == robot), None)
            return None if ball is None else round(math.dist(ball.position, layout.jack), 4)
        jack = self.last_seen.get("jack", layout.jack)
        return round(math.dist(self.last_seen.get(robot, self.homes[robot]), jack), 4)

    def _measure(self, now: float) -> None:
        assert self.end is not None and self.turn is not None and self.turn.robot is not None
        robot = self.turn.robot
        self.end.rules.record(self._layout())
        distance = None if self.turn.jack else self.distance(robot)
        dead = robot in self.end.dead or (self.turn.jack and not self.end.rules.layout.jack_on_court)
        if self.last_throw is not None:
            self.last_throw.update(distance_m=distance, dead=dead)
        self.emit(
            "boccia_ball_stopped",
            self.turn.seat.slot,
            robot=robot,
            distance_m=distance,
            dead=dead,
            message="game.boccia.ball_dead" if dead else "game.boccia.ball_stopped",
        )
        if not self.turn.jack:
            self._scored.append(
                BocciaThrowResult(
                    self.turn.seat.info.participant_id, self.end.number, len(self.end.order), robot, distance, now
                )
            )
        self._after_throw(now)

    def _after_throw(self, now: float) -> None:
        assert self.end is not None
        self.turn = None
        if not self.end.rules.layout.jack_on_court:
            self._set_stage("replacing_jack")
            if self._playable("jack") is None:
                self._send("jack", self.cross)
            return
        self._next_turn(now)

    def _jack_replaced(self, now: float) -> None:
        assert self.end is not None
        layout = self._layout()
        if not layout.jack_on_court:
            self._set_stage("jack_off_court")  # staff put it on the cross by hand; the camera sees it
            return
        self.end.rules.layout = layout
        self.emit(
            "boccia_jack_replaced", None, position=list(layout.jack or self.cross), message="game.boccia.jack_replaced"
        )
        self._next_turn(now)

    def _forfeit(self, robot: str, now: float) -> None:
        assert self.end is not None and self.turn is not None
        self.end.order.append(robot)
        self.end.thrower[robot] = self.turn.seat
        self.end.dead.add(robot)
        self.end.rules.record(self._layout())
        self.emit("boccia_ball_forfeited", self.turn.seat.slot, robot=robot, message="game.boccia.ball_forfeited")
        self._scored.append(
            BocciaThrowResult(
                self.turn.seat.info.participant_id, self.end.number, len(self.end.order), robot, None, now
            )
        )
        self.paused_robot = None
        self._after_throw(now)

    def _finish_end(self, now: float) -> None:
        assert self.end is not None
        score = self.match.finish_end(self.end.rules)
        winner = self._end_winner(score)
        points = score.points[score.side] if score.side is not None else max(score.points.values())
        side = None if score.side is None else str(score.side)
        self._scored.append(BocciaEndResult(self.end.number, winner, side, points, now))
        self.emit(
            "boccia_end",
            None,
            end=self.end.number,
            side=side,
            points={str(s): p for s, p in score.points.items()},
            totals=self.totals(),
            message="game.boccia.end_tie" if score.side is None else f"game.boccia.end_{score.side}",
        )
        if self.match.finished:
            winner_side = self.match.winner()
            self.emit(
                "boccia_match",
                None,
                winner=str(winner_side) if winner_side else "draw",
                totals=self.totals(),
                message=f"game.boccia.match_{winner_side or 'draw'}",
            )
        self._set_stage("end_over")

    def _end_winner(self, score: EndScore) -> int | None:
        """The participant whose ball was the winning side's closest to the jack."""
        assert self.end is not None
        if score.side is None:
            return None
        best = [(self.distance(r), r) for r in self.end.order if side_of(r) is score.side]
        best = [(d, r) for d, r in best if d is not None]
        return self.end.thrower[min(best)[1]].info.participant_id if best else None

    def totals(self) -> dict[str, int]:
        return {str(s): p for s, p in self.match.totals().items()}

    def _round_over(self) -> bool:
        return self.stage == "over"

    def _round_results(self, now: float) -> dict[int, dict[str, Any]]:
        self._stop_goals()
        winner = self.match.winner() if self.match.finished else None
        out = {}
        for side, seats in self.sides.items():
            for seat in seats:
                if seat.slot in out:  # a player alone plays both sides
                    continue
                out[seat.slot] = {
                    "cleared": winner is side or (winner is None and self.match.finished),
                    "points": self.match.totals()[side],
                    "side": str(side),
                    "totals": self.totals(),
                    "winner": str(winner) if winner else ("draw" if self.match.finished else None),
                    "ends": len(self.match.results),
                }
        return out

    def drain_results(self) -> list[BocciaThrowResult | BocciaEndResult]:
        out, self._scored = self._scored, []
        return out

    def _game_records(self) -> list[Outcome]:
        out: list[Outcome] = []
        for r in self.drain_results():
            if isinstance(r, BocciaThrowResult):
                out.append(
                    BocciaThrowOutcome(
                        session_id=self.session_id,
                        participant_id=r.participant_id,
                        end_no=r.end_no,
                        throw_no=r.throw_no,
                        ball=r.ball,
                        distance_m=r.distance_m,
                        created_at=self.at(r.at),
                    )
                )
            else:
                out.append(
                    BocciaEndOutcome(
                        session_id=self.session_id,
                        end_no=r.end_no,
                        winner_participant_id=r.winner_participant_id,
                        winner_side=r.winner_side,
                        points=r.points,
                        created_at=self.at(r.at),
                    )
                )
        return out

    def _game_state(self) -> dict[str, Any]:
        return game_state(self)
