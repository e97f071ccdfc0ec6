"""The room engine every game runs on: a fixed tick, the lifecycle, paused players, outputs.

lobby → calibration (T-pose) → countdown → play → results, then countdown for the next round,
until the last round's results (finished). The engine never touches sockets or SQL. `GameRoom` is
a `server.games.room.Room`: the hub calls `tick(now)` at its fixed rate (`advance(now)` runs the
fixed ticks up to it), an input first runs the ticks due before its `now` (so it is applied at its
own time), and `drain` hands over every event (for the session's numbered stream) and the outcomes
as database records. A game subclasses `GameRoom` and fills in the play hooks, so it runs the same
live, from a recorded stream, and in a test with a simulated clock. Bad input never raises: it is
counted, reported as an `input_rejected` event (rate limited) and ignored, so the other players'
game goes on. Rules and codes: docs/games.md.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from enum import StrEnum
from typing import Any

import numpy as np

from server.estimation.poses import POSE_NAMES
from server.games.exercise_scoring import ExerciseScore, Sample, score_movement
from server.games.pose_hold import HoldConfig, PoseHold
from server.games.room import Event, PlayerInfo, PoseInput, Room, RoomOutput
from server.protocol.events import event_data
from server.protocol.game_state import GameState
from server.protocol.messages import CORE_EVENT_KINDS, FrameRef, PlayerState, PlayerStatus, Skeleton, skeleton
from server.protocol.records import ExerciseOutcome, Outcome, SyncOutcome

TICK_HZ = 30.0
COUNTDOWN_S = 3.0  # "3, 2, 1" before every round
RESUME_S = 3.0  # the same after a pause, so nobody is surprised
RESULTS_S = 8.0  # the results stay on the screen this long before the next round
CALIBRATION_WAIT_S = 20.0  # players who calibrated wait this long for the others, then start
HELP_EVERY_S = 30.0  # a "please help" event for staff while someone cannot calibrate
NOT_SEEN_S = 2.0  # no tracked frame for this long: the player is paused ("not_seen")
FUTURE_TOLERANCE_S = 1.0  # a frame's clock may run ahead of the server's by this much
FUTURE_RESYNC = 3  # this many "from the future" frames in a row: the phone's clock jumped, follow it
MAX_CATCH_UP_S = 2.0  # a longer gap in `now` is skipped, not replayed (acts as a pause)
REPORT_EVERY_S = 5.0  # at most one input_rejected event per player and code in this time
SAMPLES_S = 20.0  # movement history kept per player for exercise scoring
EVENT_WINDOW = 64  # game events repeated in game_state["events"] for displays that read them there
STATUSES = frozenset({"calibrating", "tracking", "no_person", "bad_input"})


class Phase(StrEnum):
    LOBBY = "lobby"
    CALIBRATION = "calibration"
    COUNTDOWN = "countdown"
    PLAY = "play"
    RESULTS = "results"
    FINISHED = "finished"


class GameConfigError(ValueError):
    """A game setting outside its documented range; `code` is stable (e.g. game.error.tempo)."""

    def __init__(self, code: str, detail: str):
        super().__init__(f"{code}: {detail}")
        self.code = code
        self.detail = detail


@dataclass(frozen=True)
class GameOutcome:
    """One scored exercise of one player (times are room seconds; `drain` makes datetimes)."""

    slot: int
    participant_id: int
    round: int
    template: str
    dtw_score: float
    pose_accuracy: float | None
    reaction_time_s: float | None
    quality: float
    duration_s: float
    frames: int
    started_at: float
    ended_at: float
    range_of_motion: dict | None = None  # degrees, from the scored slice


@dataclass
class Seat:
    """A player in the room, bound to the pose events of their primary camera."""

    info: PlayerInfo
    hold: PoseHold
    connected: bool = True
    left: bool = False
    status: PlayerStatus = "waiting"
    calibration_progress: float = 0.0
    calibrated: bool = False
    pose: str | None = None
    pose_confidence: float = 0.0
    angles: np.ndarray | None = None
    keypoints: Skeleton | None = None  # the latest 2D skeleton, for displays
    last_frame: FrameRef | None = None
    last_t: float | None = None  # capture clock of the last accepted frame
    last_now: float | None = None  # room clock when it arrived
    future_streak: int = 0  # consecutive frames rejected as from the future
    last_seen: float | None = None  # room clock of the last tracked frame
    samples: deque[Sample] = field(default_factory=lambda: deque(maxlen=int(SAMPLES_S * 60)))
    points: float = 0.0
    exercises_done: int = 0
    in_round: bool = False
    paused_reason: str | None = None
    rejected: Counter[str] = field(default_factory=Counter)

    @property
    def slot(self) -> int:
        return self.info.slot

    def slice(self, start: float, end: float) -> list[Sample]:
        return [s for s in self.samples if start <= s.t <= end]


@dataclass
class _PendingExercise:
    seat: Seat
    round: int
    template: str
    start: float
    end: float
    until_s: float
    pose_window: tuple[float, float]
    reaction_time_s: float | None
    on_scored: Callable[[ExerciseScore], None] | None


def _number(value: Any) -> float:
    """A finite float, or 0.0 for anything else (a broken event must not stop the room)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return 0.0
    return x if math.isfinite(x) else 0.0


def _skeleton(values: Any) -> Skeleton | None:
    """The wire skeleton of a pose event's keypoints; anything that is not (17, 3) numbers: None."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None
    return skeleton(arr) if arr.shape == (17, 3) else None


def _finite_angles(values: Any) -> np.ndarray | None:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None
    return arr if arr.shape == (2, 4) and np.isfinite(arr).all() else None


class GameRoom(Room):
    """Lifecycle, players and outputs; games override the `_start_round` … `_game_state` hooks."""

    game = "game"
    min_players = 1
    max_players = 16
    waits_for_everyone = False  # True: the round pauses while any participant is paused
    rounds = 1
    state_model: type[GameState] = GameState  # its `game_state` (server/protocol/game_state.py)

    def __init__(self, seed: int = 0, hold: HoldConfig | None = None, tick_hz: float = TICK_HZ):
        if not (math.isfinite(tick_hz) and 1.0 <= tick_hz <= 240.0):
            raise GameConfigError("game.error.tick_rate", f"tick rate {tick_hz} Hz; allowed 1..240")
        self.rng = np.random.default_rng(seed)
        self.tick_hz = tick_hz
        self.session_id = 0  # the live session's, for the stored outcomes (set by the registry)
        self.epoch = datetime.now(UTC)  # wall clock of the room clock's start, to date the outcomes
        self.hold_config = hold or HoldConfig()
        self.period = 1.0 / tick_hz
        self.seats: dict[int, Seat] = {}
        # the session's players: with tracking from the first frame, the first phone would start
        # the round alone; the others are waited for like slow calibrators (CALIBRATION_WAIT_S)
        self.expected_players = 0
        self.phase = Phase.LOBBY
        self.round = 0
        self.play_time = 0.0
        self.ticks = 0
        self._t0: float | None = None
        self._phase_since = 0.0
        self._countdown_shown: int | None = None
        self._staff_paused = False
        self._paused = False
        self._resume_until: float | None = None
        self._help_at: float | None = None
        self._events: list[Event] = []
        self._outcomes: list[GameOutcome] = []
        self._game_seq = 0
        self._recent: deque[dict[str, Any]] = deque(maxlen=EVENT_WINDOW)
        self._pending: list[_PendingExercise] = []
        self._reported: dict[tuple[int | None, str], float] = {}
        self.unknown_inputs = 0

    # ---- clock -------------------------------------------------------------------------------
    @property
    def clock(self) -> float:
        return (self._t0 or 0.0) + self.ticks * self.period

    def advance(self, now: float) -> None:
        """Run every tick due up to `now`; a gap longer than MAX_CATCH_UP_S is skipped."""
        if not math.isfinite(now):
            self._reject(None, "bad_clock", f"now={now!r}")
            return
        if self._t0 is None:
            self._t0 = now
        if now - self.clock > MAX_CATCH_UP_S:
            self._t0 += (now - self.clock) - MAX_CATCH_UP_S
        while self.clock + self.period <= now + 1e-9:
            self.ticks += 1
            self._tick(self.clock)

    def tick(self, now: float) -> None:
        self.advance(now)

    # ---- inputs from the server ----------------------------------------------------------------
    def on_join(self, player: PlayerInfo, now: float) -> None:
        self.advance(now)
        seat = self.seats.get(player.slot)
        if seat is not None and not seat.left:
            self.on_reconnect(player.slot, now)
            return
        if sum(not s.left for s in self.seats.values()) >= self.max_players:
            self._reject(player.slot, "room_full", f"{self.game} takes {self.max_players} players")
            return
        self.seats[player.slot] = Seat(player, PoseHold(self.hold_config))
        self.emit("player_joined", player.slot, participant=player.name, message="game.lobby.welcome")

    def on_disconnect(self, slot: int, now: float) -> None:
        self.advance(now)
        seat = self._seat(slot)
        if seat is not None:
            seat.connected = False

    def on_reconnect(self, slot: int, now: float) -> None:
        self.advance(now)
        seat = self._seat(slot)
        if seat is not None:
            seat.connected = True
            self.emit("player_reconnected", slot)

    def on_leave(self, slot: int, now: float) -> None:
        self.advance(now)
        seat = self._seat(slot)
        if seat is None:
            return
        self._score_pending(math.inf, only=seat)
        seat.left, seat.connected, seat.status = True, False, "left"
        self._player_left(seat, self.clock)
        self.emit("player_left", slot)

    def on_pose(self, pose: PoseInput, now: float) -> None:
        self.advance(now)
        seat = self._seat(pose.slot)
        if seat is None:
            return
        ev, frame = pose.event, pose.frame
        status = getattr(ev, "status", None)
        t = getattr(frame, "t", math.nan)
        if status not in STATUSES or not isinstance(t, (int, float)) or not math.isfinite(t):
            self._reject(seat.slot, "bad_pose_event", f"status={status!r}, t={t!r}")
            return
        if status in ("no_person", "bad_input"):  # the pipeline's own report: shown, nothing to play
            seat.status, seat.last_frame = status, frame
            return
        if seat.last_t is not None and seat.last_now is not None:
            if t <= seat.last_t:
                self._reject(seat.slot, "pose_out_of_order", f"t={t} after t={seat.last_t}")
                return
            if t - seat.last_t > (now - seat.last_now) + FUTURE_TOLERANCE_S:
                seat.future_streak += 1
                if seat.future_streak < FUTURE_RESYNC:  # one odd frame is dropped ...
                    self._reject(
                        seat.slot,
                        "pose_from_future",
                        f"t advanced {t - seat.last_t:.2f} s in {now - seat.last_now:.2f} s",
                    )
                    return
                # ... but a clock that stays ahead (a burst after a stall, a reset clock) is followed
        seat.future_streak = 0
        seat.last_t, seat.last_now, seat.last_frame = t, now, frame
        seat.keypoints = _skeleton(getattr(ev, "keypoints", None))
        seat.status = status
        seat.calibration_progress = min(max(_number(getattr(ev, "calibration_progress", 0.0)), 0.0), 1.0)
        if status == "calibrating" and seat.calibrated:
            seat.calibrated = False
            seat.hold.reset()
        if status != "tracking":
            return
        if not seat.calibrated:
            seat.calibrated = True
            self.emit("calibrated", seat.slot, frame=frame.frame, message="game.calibration.done")
        angles = _finite_angles(getattr(ev, "angles", None))
        name = getattr(ev, "pose", None)
        name = name if name in POSE_NAMES else None
        conf = _number(getattr(ev, "pose_confidence", 0.0))
        seat.pose, seat.pose_confidence, seat.angles = name, conf, angles
        if angles is None:
            return
        seat.last_seen = now
        seat.samples.append(Sample(now, angles, name))
        if seat.hold.update(now, name, conf):
            self.emit("pose_changed", seat.slot, pose=seat.hold.held, frame=frame.frame)

    def pause(self, now: float) -> None:
        """Staff pause: the round stops where it is (idempotent)."""
        self.advance(now)
        self._staff_paused = True

    def resume(self, now: float) -> None:
        """Staff resume: a short countdown, then the round goes on (idempotent)."""
        self.advance(now)
        self._staff_paused = False

    def dispose(self, now: float) -> None:
        """The session ends: what is in progress is scored, everyone leaves."""
        self.advance(now)
        if self.phase is Phase.PLAY:
            self._end_round(self.clock)
        self._score_pending(math.inf)
        for slot, seat in self.seats.items():
            if not seat.left:
                self.on_leave(slot, now)
        self._set_phase(Phase.FINISHED, self.clock)

    # ---- outputs -------------------------------------------------------------------------------
    def take(self) -> tuple[list[Event], list[GameOutcome]]:
        """The events and scored exercises since the last take, as the game has them."""
        events, outcomes = self._events, self._outcomes
        self._events, self._outcomes = [], []
        return events, outcomes

    def drain(self) -> RoomOutput:
        """For the hub: every event (for the numbered stream), the outcomes as database records."""
        events, outcomes = self.take()
        out = RoomOutput(events=events)
        for ev in events:
            if ev.kind == "sync_result":
                out.outcomes.append(self._sync(ev.data))
            if ev.kind not in CORE_EVENT_KINDS:
                self._game_seq += 1
                self._recent.append({"game_seq": self._game_seq, "kind": ev.kind, "player": ev.slot, "data": ev.data})
        out.outcomes.extend(self._record(o) for o in outcomes)
        out.outcomes.extend(self._game_records())
        return out

    def at(self, room_time: float) -> datetime:
        """The wall-clock time of a room time (seconds of the room clock)."""
        return self.epoch + timedelta(seconds=room_time - (self._t0 or 0.0))

    def _record(self, o: GameOutcome) -> ExerciseOutcome:
        """The record of a game's exercise: its fields as the game scored them, in wall-clock time."""
        fields = {f.name: getattr(o, f.name) for f in dataclasses.fields(ExerciseOutcome) if f.name != "session_id"}
        times = {"started_at": self.at(o.started_at), "ended_at": self.at(o.ended_at)}
        return ExerciseOutcome(**{**fields, **times, "session_id": self.session_id})

    def _sync(self, data: dict[str, Any]) -> SyncOutcome:
        a, b = (self.seats[slot].info.participant_id for slot in data["players"])
        lock_a, lock_b = data["beat_locking"]
        return SyncOutcome(
            session_id=self.session_id,
            participant_a=a,
            participant_b=b,
            round=data["round"],
            correlation=data["correlation"],
            lag_s=data["lag_s"],
            angle_dtw=data["angle_dtw"],
            beat_locking_a=lock_a,
            beat_locking_b=lock_b,
        )

    def _game_records(self) -> list[Outcome]:
        """A game's own outcomes (boccia's throws and ends) as database records."""
        return []

    def state(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]:
        """For the displays (read only: the hub's `tick` runs the clock); the game events of the
        numbered stream are repeated, with their own `game_seq`, in `game_state["events"]`."""
        players, state = self._view()
        state["events"] = list(self._recent)
        return players, state

    def snapshot(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]:
        """The clock run up to `now`, then the room's state (games' tests and tools)."""
        self.advance(now)
        return self._view()

    def _view(self) -> tuple[list[PlayerState], dict[str, Any]]:
        players = [
            PlayerState(
                slot=s.slot,
                participant=s.info.name,
                connected=s.connected,
                status=s.status,
                calibration_progress=s.calibration_progress,
                pose=s.pose,
                pose_confidence=s.pose_confidence,
                angles=None if s.angles is None else s.angles.tolist(),
                score=s.points,
                exercises_done=s.exercises_done,
                last_frame=s.last_frame,
                keypoints=s.keypoints,
            )
            for s in sorted(self.seats.values(), key=lambda s: s.slot)
        ]
        state = {
            "phase": self.phase.value,
            "round": self.round,
            "rounds": self.rounds,
            "paused": self._paused or self._staff_paused,
            "staff_paused": self._staff_paused,
            "countdown": self._countdown_left(self.clock),
            "seats": {
                str(s.slot): {
                    "held_pose": s.hold.held,
                    "paused": s.paused_reason,
                    "in_round": s.in_round,
                    "points": round(s.points, 1),
                    "rejected": dict(s.rejected),
                }
                for s in self.seats.values()
            },
            "unknown_inputs": self.unknown_inputs,
        }
        state.update(self._game_state())
        self.state_model.model_validate(state)  # a key the model lacks, or of another type, fails here
        return players, state

    def emit(self, kind: str, slot: int | None = None, **data: Any) -> None:
        self._events.append(Event(kind, slot, event_data(kind, data)))  # type: ignore[arg-type]

    def schedule_exercise(
        self,
        seat: Seat,
        template: str,
        start: float,
        end: float,
        until_s: float,
        pose_window: tuple[float, float],
        reaction_time_s: float | None,
        on_scored: Callable[[ExerciseScore], None] | None = None,
    ) -> None:
        """Score seat's movement between room times start..end once `end` has passed."""
        self._pending.append(
            _PendingExercise(seat, self.round, template, start, end, until_s, pose_window, reaction_time_s, on_scored)
        )

    # ---- hooks for games -----------------------------------------------------------------------
    def _start_round(self, players: list[Seat], now: float) -> None:
        raise NotImplementedError

    def _play_tick(self, dt: float, now: float) -> None:
        raise NotImplementedError

    def _round_over(self) -> bool:
        raise NotImplementedError

    def _round_results(self, now: float) -> dict[int, dict[str, Any]]:
        """Per participant slot: a dict with at least `cleared` (bool) and `points`."""
        raise NotImplementedError

    def _game_state(self) -> dict[str, Any]:
        return {}

    def _player_left(self, seat: Seat, now: float) -> None:
        """A participant left for good (the game may end their part of the round)."""

    def participants(self) -> list[Seat]:
        return [s for s in self.seats.values() if s.in_round and not s.left]

    # ---- the tick ----------------------------------------------------------------------------
    def _tick(self, now: float) -> None:
        for seat in self.seats.values():
            if seat.hold.expire(now):
                self.emit("pose_changed", seat.slot, pose=None)
            self._update_pause(seat, now)
        self._score_pending(now)
        handler = {
            Phase.LOBBY: self._lobby,
            Phase.CALIBRATION: self._calibration,
            Phase.COUNTDOWN: self._countdown,
            Phase.PLAY: self._play,
            Phase.RESULTS: self._results,
        }.get(self.phase)
        if handler is not None:
            handler(now)

    def _update_pause(self, seat: Seat, now: float) -> None:
        reason = None
        if seat.in_round and not seat.left and self.phase in (Phase.COUNTDOWN, Phase.PLAY):
            if not seat.connected:
                reason = "disconnected"
            elif not seat.calibrated:
                reason = "calibrating"
            elif seat.last_seen is None or now - seat.last_seen > NOT_SEEN_S:
                reason = "not_seen"
        if reason == seat.paused_reason:
            return
        if reason is None:
            self.emit("player_resumed", seat.slot, message="game.resumed")
        else:
            self.emit("player_paused", seat.slot, reason=reason, message=f"game.paused.{reason}", name=seat.info.name)
        seat.paused_reason = reason

    def _set_phase(self, phase: Phase, now: float) -> None:
        if phase is self.phase:
            return
        self.phase, self._phase_since = phase, now
        self._countdown_shown = None
        self.emit("phase_changed", None, phase=phase.value, round=self.round, message=f"game.phase.{phase.value}")

    def _ready(self) -> list[Seat]:
        return [s for s in self.seats.values() if not s.left and s.connected and s.calibrated]

    def _present(self) -> list[Seat]:
        return [s for s in self.seats.values() if not s.left and s.connected]

    def _lobby(self, now: float) -> None:
        if len(self._present()) >= self.min_players:
            self._set_phase(Phase.CALIBRATION, now)
            self._help_at = now + HELP_EVERY_S

    def _calibration(self, now: float) -> None:
        present, ready = self._present(), self._ready()
        if len(present) < self.min_players and len(ready) < self.min_players:
            self._set_phase(Phase.LOBBY, now)
            return
        waiting = [s for s in present if not s.calibrated]
        not_joined = self.expected_players - len(self.seats)
        waited = now - self._phase_since >= CALIBRATION_WAIT_S
        if len(ready) >= self.min_players and ((not waiting and not_joined <= 0) or waited):
            for seat in waiting:
                self.emit("sitting_out", seat.slot, message="game.calibration.sitting_out", name=seat.info.name)
            self._enter_countdown(ready, now)
        elif self._help_at is not None and now >= self._help_at:
            self._help_at = now + HELP_EVERY_S
            self.emit(
                "help_needed",
                None,
                players=[s.slot for s in waiting],
                message="game.calibration.slow" if waiting else "game.waiting_for_players",
            )

    def _enter_countdown(self, players: list[Seat], now: float) -> None:
        for seat in self.seats.values():
            seat.in_round = seat in players
        self._set_phase(Phase.COUNTDOWN, now)

    def _countdown_left(self, now: float) -> float | None:
        if self.phase is Phase.COUNTDOWN:
            return max(0.0, COUNTDOWN_S - (now - self._phase_since))
        if self._resume_until is not None:
            return max(0.0, self._resume_until - now)
        return None

    def _countdown(self, now: float) -> None:
        if self._staff_paused or not self.participants():
            self._phase_since = now  # hold the countdown at its start
            if not self.participants():
                self._set_phase(Phase.CALIBRATION, now)
            return
        left = self._countdown_left(now) or 0.0
        shown = math.ceil(left - 1e-9)
        if shown != self._countdown_shown and shown > 0:
            self._countdown_shown = shown
            self.emit("countdown", None, seconds=shown, message="game.countdown")
        if left <= 0:
            self.round += 1
            self.play_time = 0.0
            self._set_phase(Phase.PLAY, now)
            players = self.participants()
            self._start_round(players, now)
            self.emit(
                "round_started", None, round=self.round, players=[s.slot for s in players], at=now, message="game.start"
            )

    def _play(self, now: float) -> None:
        players = self.participants()
        if not players:
            self._end_round(now)
            return
        paused = [s for s in players if s.paused_reason]
        room_paused = self._staff_paused or len(paused) == len(players) or (self.waits_for_everyone and bool(paused))
        if room_paused and not self._paused:
            self._paused, self._resume_until = True, None
            by = "staff" if self._staff_paused else "players"
            self.emit(
                "room_paused",
                None,
                by=by,
                players=[s.slot for s in paused],
                message="game.paused.staff" if by == "staff" else "game.paused.waiting",
            )
        elif not room_paused and self._paused:
            self._paused, self._resume_until = False, now + RESUME_S
            self.emit("room_resumed", None, seconds=RESUME_S, message="game.resumed")
        if self._paused:
            return
        if self._resume_until is not None:
            if now < self._resume_until:
                return
            self._resume_until = None
        self.play_time += self.period
        self._play_tick(self.period, now)
        if self._round_over() and not any(job.round == self.round for job in self._pending):
            self._end_round(now)

    def _end_round(self, now: float) -> None:
        results = self._round_results(now)
        self._score_pending(math.inf)
        for slot, result in sorted(results.items()):
            message = "game.round.cleared" if result.get("cleared") else "game.round.keep_going"
            self.emit("round_result", slot, round=self.round, message=message, **result)
        for seat in self.seats.values():
            seat.in_round, seat.paused_reason = False, None
        self._paused, self._resume_until = False, None
        self._set_phase(Phase.RESULTS, now)

    def _results(self, now: float) -> None:
        if now - self._phase_since < RESULTS_S:
            return
        if self.round >= self.rounds:
            self._set_phase(Phase.FINISHED, now)
            self.emit("game_over", None, rounds=self.round, message="game.over")
            return
        ready = self._ready()
        if len(ready) >= self.min_players:
            self._enter_countdown(ready, now)
        else:
            self._set_phase(Phase.CALIBRATION, now)
            self._help_at = now + HELP_EVERY_S

    # ---- helpers ---------------------------------------------------------------------------------
    def _seat(self, slot: int) -> Seat | None:
        seat = self.seats.get(slot)
        if seat is None:
            self.unknown_inputs += 1
            self._reject(slot, "unknown_player", f"no player in slot {slot!r}")
            return None
        if seat.left:
            self._reject(slot, "player_left", f"player {slot} has left")
            return None
        return seat

    def _reject(self, slot: int | None, code: str, detail: str) -> None:
        seat = self.seats.get(slot) if slot is not None else None
        if seat is not None:
            seat.rejected[code] += 1
        key = (slot, code)
        last = self._reported.get(key)
        if last is None or self.clock - last >= REPORT_EVERY_S:
            self._reported[key] = self.clock
            self.emit("input_rejected", slot, code=f"game.error.{code}", detail=detail)

    def _score_pending(self, now: float, only: Seat | None = None) -> None:
        keep = []
        for job in self._pending:
            if job.end > now or (only is not None and job.seat is not only):
                keep.append(job)
                continue
            self._score(job)
        self._pending = keep

    def _score(self, job: _PendingExercise) -> None:
        samples = job.seat.slice(job.start, job.end)
        result = score_movement(samples, job.template, job.until_s, job.pose_window)
        if result is None:
            return
        seat = job.seat
        started, ended = samples[0].t, samples[-1].t
        outcome = GameOutcome(
            seat.slot,
            seat.info.participant_id,
            job.round,
            job.template,
            result.dtw_score,
            result.pose_accuracy,
            job.reaction_time_s,
            result.quality,
            ended - started,
            result.frames,
            started,
            ended,
            result.range_of_motion,
        )
        self._outcomes.append(outcome)
        seat.exercises_done += 1
        self.emit(
            "exercise_result",
            seat.slot,
            template=job.template,
            round=job.round,
            dtw_score=result.dtw_score,
            pose_accuracy=result.pose_accuracy,
            reaction_time_s=job.reaction_time_s,
            quality=result.quality,
            frames=result.frames,
            duration_s=outcome.duration_s,
        )
        if job.on_scored is not None:
            job.on_scored(result)
