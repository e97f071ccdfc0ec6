"""The `data` of each room event kind (`RoomEvent.data`, the numbered event stream), one model per
kind; `TypedRoomEvent` is their union, told apart by `kind` (the JSON Schema of `RoomEvent`).

Rooms build an event's data as keyword arguments and check them with `event_data` as they emit it,
so that a missing, misspelt or mistyped field fails in the games' tests; what travels is the data
exactly as built. What each kind means: docs/protocol.md, docs/games.md, docs/boccia.md. A `message`
is a translation key of server/i18n (with the other fields as its parameters).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union, cast

from pydantic import BaseModel, ConfigDict, Field, create_model

Slots = list[int]


class _Data(BaseModel):
    model_config = ConfigDict(extra="forbid")


class MessageData(_Data):
    """Only a translation key to show."""

    message: str


class NoData(_Data):
    pass


class PlayerJoinedData(_Data):
    participant: str
    message: str | None = None  # games only


class CalibratedData(_Data):
    frame: int
    message: str | None = None  # games only


class PoseChangedData(_Data):
    pose: str | None
    frame: int | None = None  # None: the pose was let go without a frame (a pause)


class ExerciseStartedData(_Data):
    template: str
    frame: int


class ExerciseResultData(_Data):
    template: str
    round: int | None = None  # games only
    match: float | None = None  # the plain exercise room: movement match 0..100
    dtw_score: float
    pose_accuracy: float | None
    reaction_time_s: float | None = None  # games only
    quality: float | None
    frames: int
    duration_s: float


class SessionEndedData(_Data):
    reason: str | None = None  # an error code when the session ended on an error


class PhaseChangedData(MessageData):
    phase: str
    round: int


class CountdownData(MessageData):
    seconds: int


class RoundStartedData(MessageData):
    round: int
    players: Slots
    at: float


class SyncFigures(_Data):
    correlation: float | None
    lag_s: float | None
    angle_dtw: float | None
    beat_locking: list[float | None]


class RoundResultData(MessageData):
    """Every game's `cleared` and `points`, then the game's own figures."""

    round: int
    cleared: bool
    points: float
    # rhythm
    passed: int | None = None
    gates: int | None = None
    missed: int | None = None
    tempo_bpm: float | None = None
    window_s: float | None = None
    mean_offset_s: float | None = None
    # whack-a-mole
    hits: int | None = None
    moles: int | None = None
    team_reaction_s: float | None = None
    reaction_s: float | None = None
    role: str | None = None
    sync: SyncFigures | None = None
    # boccia
    side: str | None = None
    totals: dict[str, int] | None = None
    winner: str | None = None
    ends: int | None = None


class GameOverData(MessageData):
    rounds: int


class HelpNeededData(MessageData):
    players: Slots


class SittingOutData(MessageData):
    name: str


class PlayerPausedData(MessageData):
    reason: str
    name: str


class RoomPausedData(MessageData):
    by: str
    players: Slots


class RoomResumedData(MessageData):
    seconds: float


class InputRejectedData(_Data):
    code: str
    detail: str


class SyncResultData(SyncFigures):
    round: int
    players: Slots


class DifficultyChangedData(MessageData):
    tempo_bpm: float | None = None  # rhythm
    window_s: float | None = None
    up_s: float | None = None  # whack-a-mole


class GateSpawnedData(_Data):
    index: int
    pose: str
    lane: int
    arrives_in_s: float


class GateCueData(MessageData):
    index: int
    pose: str


class GatePassedData(MessageData):
    index: int
    pose: str
    offset_s: float | None
    points: float


class MoleUpData(MessageData):
    index: int
    row: int
    col: int
    up_s: float
    column_pose: str
    row_pose: str


class MoleHitData(MessageData):
    index: int
    reaction_s: float | None
    points: float


class MoleHidData(MessageData):
    index: int


class CourtRobot(_Data):
    robot: str
    reason: str


class BocciaCourtFailedData(MessageData):
    robots: list[CourtRobot]


class BocciaCourtData(MessageData):
    code: str
    robots: list[str]
    robot: str


class BocciaTurnData(MessageData):
    side: str
    jack: bool
    name: str


class BocciaThrowData(MessageData):
    robot: str
    side: str
    jack: bool
    strength: float
    aim_deg: float
    arm: str
    name: str


class BocciaBallStoppedData(MessageData):
    robot: str
    distance_m: float | None
    dead: bool


class BocciaBallOutData(MessageData):
    robot: str
    seen: bool


class BocciaRobotData(MessageData):
    robot: str


class BocciaJackReplacedData(MessageData):
    position: list[float]


class BocciaEndStartedData(MessageData):
    end: int
    starting: str


class BocciaEndData(MessageData):
    end: int
    side: str | None
    points: dict[str, int]
    totals: dict[str, int]


class BocciaMatchData(MessageData):
    winner: str
    totals: dict[str, int]


class BocciaPausedData(MessageData):
    reason: str
    robot: str | None


EVENT_DATA: dict[str, type[_Data]] = {  # every kind of `messages.EventKind` (a test holds them together)
    "player_joined": PlayerJoinedData,
    "player_left": NoData,
    "player_reconnected": NoData,
    "calibrated": CalibratedData,
    "pose_changed": PoseChangedData,
    "exercise_started": ExerciseStartedData,
    "exercise_result": ExerciseResultData,
    "session_ended": SessionEndedData,
    "phase_changed": PhaseChangedData,
    "countdown": CountdownData,
    "round_started": RoundStartedData,
    "round_result": RoundResultData,
    "game_over": GameOverData,
    "help_needed": HelpNeededData,
    "sitting_out": SittingOutData,
    "player_paused": PlayerPausedData,
    "player_resumed": MessageData,
    "room_paused": RoomPausedData,
    "room_resumed": RoomResumedData,
    "input_rejected": InputRejectedData,
    "sync_result": SyncResultData,
    "difficulty_changed": DifficultyChangedData,
    "gate_spawned": GateSpawnedData,
    "gate_cue": GateCueData,
    "gate_passed": GatePassedData,
    "gate_missed": GateCueData,
    "mole_up": MoleUpData,
    "mole_hit": MoleHitData,
    "mole_hid": MoleHidData,
    "boccia_court": BocciaCourtData,
    "boccia_court_failed": BocciaCourtFailedData,
    "boccia_turn": BocciaTurnData,
    "boccia_throw": BocciaThrowData,
    "boccia_ball_stopped": BocciaBallStoppedData,
    "boccia_ball_out": BocciaBallOutData,
    "boccia_ball_forfeited": BocciaRobotData,
    "boccia_jack_replaced": BocciaJackReplacedData,
    "boccia_end_started": BocciaEndStartedData,
    "boccia_end": BocciaEndData,
    "boccia_match": BocciaMatchData,
    "boccia_paused": BocciaPausedData,
    "boccia_resumed": MessageData,
}


def event_data(kind: str, data: dict[str, Any]) -> dict[str, Any]:
    """`data` if it is what events of `kind` carry; else pydantic's ValidationError (KeyError: no
    such kind)."""
    EVENT_DATA[kind].model_validate(data)
    return data


def _event(kind: str, data: type[_Data]) -> type[BaseModel]:
    name = "".join(part.title() for part in kind.split("_")) + "Event"
    return create_model(
        name,
        __config__=ConfigDict(extra="forbid"),
        seq=(int, Field(ge=1)),
        kind=(cast(Any, Literal[kind]), ...),
        player=(int | None, None),
        data=(data, ...),
    )


TypedRoomEvent: Any = Annotated[
    Union[tuple(_event(kind, data) for kind, data in EVENT_DATA.items())],  # noqa: UP007 (a runtime tuple)
    Field(discriminator="kind"),
]
"""A numbered event told apart by its kind, each with its data's model (what `RoomEvent` documents)."""
