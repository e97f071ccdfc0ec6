"""The rhythm game (thesis §5.1.1): steer a red ball through falling gates by holding postures.

Each player has their own track of five lanes, one per calisthenics pose. Gates fall at a speed
set by the tempo (a gate every `beats_between` beats, falling for `fall_beats` beats); a gate is
open in one lane only, marked with that lane's pose. The ball sits in the lane of the pose the
player holds (hysteresis, server.games.pose_hold), and at home (no lane) otherwise. A gate is passed
when the ball is in its lane within ±window of the gate reaching the ball. Misses widen the window
and, after two in a row, slow the tempo; a streak brings both back towards the session's setting
(never beyond). Nothing is ever taken away: points come from passed gates, timing on the beat, and
the DTW quality of every move. Several players may play side by side, each on their own track; a
paused player's track waits for them while the others go on. Rules and events: docs/games.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from server.games.engine import GameConfigError, GameRoom, Seat
from server.games.exercise_scoring import ExerciseScore
from server.games.pose_hold import HoldConfig
from server.protocol.game_state import RhythmState

LANES = ("left_up", "arms_side", "arms_up", "arms_forward", "right_up")
MIN_BPM, MAX_BPM = 30.0, 120.0
SLOWEST_SHARE = 0.7  # adaptation never goes below this share of the session's tempo
MOVE_LEAD_S = 2.0  # a move is scored from this long before the gate arrives …
MOVE_TAIL_S = 0.5  # … until this long after, against the pose template's first 2.5 s
PASS_POINTS, TIMING_POINTS, QUALITY_POINTS = 100.0, 50.0, 50.0


@dataclass(frozen=True)
class RhythmSettings:
    tempo_bpm: float = 60.0
    gates: int = 10
    beats_between: float = 4.0
    fall_beats: float = 8.0
    window_s: float = 0.8
    max_window_s: float = 1.6
    window_step_s: float = 0.2
    pass_share: float = 0.6
    rounds: int = 3
    chart: tuple[str, ...] | None = None  # the open lane's pose per gate; None: seeded random

    def validate(self) -> RhythmSettings:
        check_tempo(self.tempo_bpm)
        if not 1 <= self.gates <= 200:
            raise GameConfigError("game.error.gates", f"{self.gates} gates; allowed 1..200")
        if not 1 <= self.rounds <= 20:
            raise GameConfigError("game.error.rounds", f"{self.rounds} rounds; allowed 1..20")
        if not (self.beats_between >= 1 and self.fall_beats >= 1 and 0.1 <= self.window_s <= self.max_window_s):
            raise GameConfigError("game.error.timing", "beats_between, fall_beats >= 1; 0.1 <= window <= max")
        if self.chart is not None and (len(self.chart) < self.gates or set(self.chart) - set(LANES)):
            raise GameConfigError("game.error.chart", f"chart needs {self.gates} poses from {LANES}")
        return self


def check_tempo(bpm: float) -> float:
    if not (isinstance(bpm, (int, float)) and math.isfinite(bpm) and MIN_BPM <= bpm <= MAX_BPM):
        raise GameConfigError("game.error.tempo", f"tempo {bpm!r} BPM; allowed {MIN_BPM:g}..{MAX_BPM:g}")
    return float(bpm)


@dataclass
class Gate:
    index: int
    pose: str
    spawn_beat: float
    arrive_beat: float
    result: str | None = None  # "passed" | "missed"
    cued_at: float | None = None  # room time it became the next gate to reach the ball
    entered_at: float | None = None  # first time the ball was in its lane after the cue
    offset_s: float | None = None  # entering its lane relative to its arrival (negative: early)

    @property
    def lane(self) -> int:
        return LANES.index(self.pose)


@dataclass
class Track:
    seat: Seat
    tempo: float
    window_s: float
    gates: list[Gate]
    beat: float = 0.0
    spawned: int = 0
    streak: int = 0
    misses_in_row: int = 0
    points: float = 0.0
    qualities: list[float] = field(default_factory=list)

    @property
    def done(self) -> bool:
        return all(g.result is not None for g in self.gates)

    def lane(self) -> int | None:
        held = self.seat.hold.held
        return LANES.index(held) if held in LANES else None


class RhythmRoom(GameRoom):
    game = "rhythm"
    state_model = RhythmState

    def __init__(
        self,
        settings: RhythmSettings | None = None,
        seed: int = 0,
        hold: HoldConfig | None = None,
        tick_hz: float = 30.0,
    ):
        self.settings = (settings or RhythmSettings()).validate()
        super().__init__(seed, hold, tick_hz)
        self.rounds = self.settings.rounds
        self.tracks: dict[int, Track] = {}
        self._difficulty: dict[int, tuple[float, float]] = {}  # slot -> (tempo, window) carried over

    # ---- staff input -----------------------------------------------------------------------------
    def set_tempo(self, bpm: float, now: float) -> None:
        """Change the session's tempo; out of range: rejected with game.error.tempo, play goes on."""
        self.advance(now)
        try:
            tempo = check_tempo(bpm)
        except GameConfigError as exc:
            self._reject(None, "tempo", exc.detail)
            return
        self.settings = replace(self.settings, tempo_bpm=tempo)
        self._difficulty.clear()
        for track in self.tracks.values():
            track.tempo = tempo
            self.emit(
                "difficulty_changed",
                track.seat.slot,
                tempo_bpm=tempo,
                window_s=track.window_s,
                message="game.rhythm.tempo_set",
            )

    # ---- hooks -------------------------------------------------------------------------------------
    def _start_round(self, players: list[Seat], now: float) -> None:
        s = self.settings
        chart = s.chart or self._random_chart(s.gates)
        self.tracks = {}
        for seat in players:
            tempo, window = self._difficulty.get(seat.slot, (s.tempo_bpm, s.window_s))
            gates = [Gate(i, chart[i], i * s.beats_between, i * s.beats_between + s.fall_beats) for i in range(s.gates)]
            self.tracks[seat.slot] = Track(seat, tempo, window, gates)

    def _random_chart(self, n: int) -> tuple[str, ...]:
        chart: list[str] = []
        for _ in range(n):
            choices = [p for p in LANES if not chart or p != chart[-1]]
            chart.append(choices[int(self.rng.integers(len(choices)))])
        return tuple(chart)

    def _play_tick(self, dt: float, now: float) -> None:
        for track in self.tracks.values():
            if not (track.seat.paused_reason or track.seat.left or track.done):
                self._advance_track(track, dt, now)

    def _advance_track(self, track: Track, dt: float, now: float) -> None:
        slot = track.seat.slot
        track.beat += dt * track.tempo / 60.0
        while track.spawned < len(track.gates) and track.gates[track.spawned].spawn_beat <= track.beat:
            gate = track.gates[track.spawned]
            track.spawned += 1
            self.emit(
                "gate_spawned",
                slot,
                index=gate.index,
                pose=gate.pose,
                lane=gate.lane,
                arrives_in_s=(gate.arrive_beat - track.beat) * 60.0 / track.tempo,
            )
        lane = track.lane()
        open_gates = [g for g in track.gates[: track.spawned] if g.result is None]
        for i, gate in enumerate(open_gates):
            if i == 0 and gate.cued_at is None:
                gate.cued_at = now
                self.emit("gate_cue", slot, index=gate.index, pose=gate.pose, message="game.rhythm.cue")
            if gate.cued_at is not None and gate.entered_at is None and lane == gate.lane:
                gate.entered_at = now
            seconds_per_beat = 60.0 / track.tempo
            to_arrival = (gate.arrive_beat - track.beat) * seconds_per_beat
            if abs(to_arrival) <= track.window_s and lane == gate.lane:
                self._resolve(track, gate, "passed", now, now + to_arrival)
            elif to_arrival < -track.window_s:
                self._resolve(track, gate, "missed", now, now + to_arrival)

    def _resolve(self, track: Track, gate: Gate, result: str, now: float, arrival: float) -> None:
        s, seat = self.settings, track.seat
        gate.result = result
        beat_s = 60.0 / track.tempo
        if result == "passed":
            gate.offset_s = (gate.entered_at if gate.entered_at is not None else now) - arrival
            timing = max(0.0, 1.0 - abs(gate.offset_s) / (2 * beat_s))
            gained = PASS_POINTS + TIMING_POINTS * timing
            track.streak += 1
            track.misses_in_row = 0
            if track.streak >= 4:
                track.streak = 0
                self._adapt(track, min(s.tempo_bpm, track.tempo * 1.05), max(s.window_s, track.window_s - 0.1))
            self.emit(
                "gate_passed",
                seat.slot,
                index=gate.index,
                pose=gate.pose,
                offset_s=gate.offset_s,
                points=gained,
                message="game.rhythm.passed",
            )
        else:
            gained = 0.0
            track.streak = 0
            track.misses_in_row += 1
            tempo = track.tempo
            if track.misses_in_row >= 2:
                track.misses_in_row = 0
                tempo = max(s.tempo_bpm * SLOWEST_SHARE, MIN_BPM, track.tempo * 0.9)
            self._adapt(track, tempo, min(s.max_window_s, track.window_s + s.window_step_s))
            self.emit("gate_missed", seat.slot, index=gate.index, pose=gate.pose, message="game.rhythm.missed")
        track.points += gained
        seat.points += gained
        reaction = None
        if gate.entered_at is not None and gate.cued_at is not None:
            reaction = gate.entered_at - gate.cued_at

        def add_quality(score: ExerciseScore) -> None:
            track.qualities.append(score.quality)
            track.points += QUALITY_POINTS * score.quality
            seat.points += QUALITY_POINTS * score.quality

        self.schedule_exercise(
            seat,
            gate.pose,
            arrival - MOVE_LEAD_S,
            arrival + MOVE_TAIL_S,
            MOVE_LEAD_S + MOVE_TAIL_S,
            (arrival - track.window_s, arrival + track.window_s),
            reaction,
            add_quality,
        )

    def _adapt(self, track: Track, tempo: float, window: float) -> None:
        if (tempo, window) == (track.tempo, track.window_s):
            return
        slower = tempo < track.tempo
        track.tempo, track.window_s = tempo, window
        self._difficulty[track.seat.slot] = (tempo, window)
        message = "game.rhythm.slower" if slower or window > self.settings.window_s else "game.rhythm.faster"
        self.emit("difficulty_changed", track.seat.slot, tempo_bpm=tempo, window_s=window, message=message)

    def _round_over(self) -> bool:
        return all(t.done or t.seat.left for t in self.tracks.values())

    def _player_left(self, seat: Seat, now: float) -> None:
        self._difficulty.pop(seat.slot, None)

    def _round_results(self, now: float) -> dict[int, dict[str, Any]]:
        out = {}
        for slot, t in self.tracks.items():
            passed = [g for g in t.gates if g.result == "passed"]
            offsets = [g.offset_s for g in passed if g.offset_s is not None]
            out[slot] = {
                "cleared": len(passed) >= self.settings.pass_share * len(t.gates),
                "passed": len(passed),
                "gates": len(t.gates),
                "missed": sum(g.result == "missed" for g in t.gates),
                "points": round(t.points, 1),
                "tempo_bpm": t.tempo,
                "window_s": t.window_s,
                "mean_offset_s": sum(offsets) / len(offsets) if offsets else None,
            }
        return out

    def _game_state(self) -> dict[str, Any]:
        tracks = {}
        for slot, t in self.tracks.items():
            visible = [g for g in t.gates[: t.spawned] if g.result is None or t.beat - g.arrive_beat < 1.0]
            tracks[str(slot)] = {
                "lane": t.lane(),
                "tempo_bpm": t.tempo,
                "window_s": t.window_s,
                "beat": t.beat,
                "points": round(t.points, 1),
                "gates": [
                    {
                        "index": g.index,
                        "pose": g.pose,
                        "lane": g.lane,
                        "result": g.result,
                        "y": min(1.0, 1.0 - (g.arrive_beat - t.beat) / self.settings.fall_beats),
                    }
                    for g in visible
                ],
            }
        return {"lanes": list(LANES), "tempo_bpm": self.settings.tempo_bpm, "tracks": tracks}
