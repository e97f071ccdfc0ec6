"""Each room's `game_state` (the `Snapshot.game_state` a display draws), one model per game.

The rooms build their state as plain dicts (that is what travels, key for key) and check it
against their model as they build it (`GameRoom.state_model`, `ExerciseRoom.state`), so a missing,
misspelt or mistyped key fails in the games' tests; the JSON Schema of a snapshot lists these
models (docs/protocol/server.schema.json). What each key means: docs/games.md, docs/boccia.md.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict

Point = list[float]  # [x, y]


class _State(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ExerciseState(_State):
    """The plain exercise room: which template everyone repeats."""

    template: str


class SeatState(_State):
    held_pose: str | None
    paused: str | None
    in_round: bool
    points: float
    rejected: dict[str, int]


class GameEventEntry(_State):
    """A game event repeated in `game_state.events` (the last 64), numbered by `game_seq`."""

    game_seq: int
    kind: str
    player: int | None
    data: dict[str, Any]


class GameState(_State):
    """What every game shows (server/games/engine.py); each game adds its own keys."""

    phase: str
    round: int
    rounds: int
    paused: bool
    staff_paused: bool
    countdown: float | None
    seats: dict[str, SeatState]
    unknown_inputs: int
    events: list[GameEventEntry] = []


class RhythmGate(_State):
    index: int
    pose: str
    lane: int
    result: str | None
    y: float


class RhythmTrack(_State):
    lane: int | None  # the lane of the pose held now
    tempo_bpm: float
    window_s: float
    beat: float
    points: float
    gates: list[RhythmGate]


class RhythmState(GameState):
    lanes: list[str]
    tempo_bpm: float
    tracks: dict[str, RhythmTrack]


class MoleCell(_State):
    row: int | None
    col: int | None


class Mole(_State):
    index: int
    row: int
    col: int


class WhackAMoleState(GameState):
    grid: int
    column_poses: list[str]
    row_poses: list[str]
    tempo_bpm: float
    up_s: float
    roles: dict[str, int]
    aim: MoleCell
    mole: Mole | None
    hits: int
    moles_done: int
    points: float


class BocciaCourt(_State):
    view_m: list[float]
    bounds_m: list[float]
    ball_radius_m: float
    cross_m: Point
    facing_rad: float


class BocciaTurn(_State):
    side: str
    slot: int
    participant: str
    jack: bool
    robot: str | None


class BocciaBall(_State):
    robot: str
    position: Point | None
    tracked: bool
    on_court: bool
    link: str | None
    thrown: bool
    side: str | None = None  # the coloured balls only, not the jack
    colour: str | None = None
    dead: bool | None = None
    distance_m: float | None = None


class BocciaSide(_State):
    slots: list[int]
    participants: list[str]
    balls_left: int


class BocciaClosest(_State):
    side: str
    distance_m: float


class BocciaThrowShown(_State):
    robot: str
    side: str
    slot: int
    participant: str
    jack: bool
    strength: float
    aim_deg: float
    distance_m: float | None
    dead: bool


class BocciaEndScored(_State):
    end: int
    side: str | None
    points: dict[str, int]


class BocciaState(GameState):
    court: BocciaCourt
    camera: str
    court_status: str
    stage: str
    end: int
    ends: int
    balls_per_side: int
    turn: BocciaTurn | None
    jack: BocciaBall
    balls: list[BocciaBall]
    sides: dict[str, BocciaSide]
    closest: BocciaClosest | None
    last_throw: BocciaThrowShown | None
    ends_scored: list[BocciaEndScored]
    totals: dict[str, int]
    winner: str | None
    paused_reason: str | None
    paused_robot: str | None


AnyGameState = ExerciseState | RhythmState | WhackAMoleState | BocciaState
