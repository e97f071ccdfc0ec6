"""Every WebSocket message of Taiso, both directions, as pydantic models (protocol version 1).

A capture `keypoints` message is a recorded-stream `FrameLine` plus the envelope fields (`type`,
`v`, `id`), so a stream line and a live phone message are one object. Camera pictures travel as
binary messages: a 4-byte big-endian header length, a JSON `FrameHeader`, then the JPEG bytes.
Reference with examples: docs/protocol.md; JSON Schemas: docs/protocol/.
"""

from __future__ import annotations

import json
import math
import struct
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, GetJsonSchemaHandler, TypeAdapter, ValidationError
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema

from server.protocol.errors import ErrorCode, message_for
from server.protocol.events import TypedRoomEvent
from server.protocol.game_state import AnyGameState
from server.protocol.stream import MAX_INT, CameraInfo, FrameLine

PROTOCOL_VERSION = 1
MessageId = Annotated[str, Field(min_length=1, max_length=64)]
JoinCode = Annotated[str, Field(pattern=r"^[0-9]{6}$")]
Version = Literal[1]


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ---- phone -> server (/ws/capture) -------------------------------------------------------------
class JoinMessage(_Message):
    """First message of a capture connection: which session (by code), player and camera."""

    type: Literal["join"]
    v: Version
    id: MessageId | None = None
    code: JoinCode
    player: int | None = Field(default=None, ge=0, le=MAX_INT, description="slot; must match the code's")
    camera: CameraInfo
    resume_token: str | None = Field(default=None, max_length=128)


class KeypointsMessage(FrameLine):
    """One camera frame of 2D keypoints (a recorded-stream line plus the envelope)."""

    type: Literal["keypoints"]
    v: Version
    id: MessageId | None = None


class FrameHeader(_Message):
    """JSON header of a binary camera-picture message (the JPEG follows it)."""

    type: Literal["frame"]
    v: Version
    id: MessageId | None = None
    camera: str = Field(min_length=1, max_length=64)
    t: float
    frame: int = Field(ge=0, le=MAX_INT)
    format: Literal["jpeg"] = "jpeg"


class RecalibrateMessage(_Message):
    """Ask for a new T-pose calibration of this phone's player."""

    type: Literal["recalibrate"]
    v: Version
    id: MessageId | None = None


class LeaveMessage(_Message):
    """The player is done: the current exercise is scored and stored, the slot is freed."""

    type: Literal["leave"]
    v: Version
    id: MessageId | None = None


class PingMessage(_Message):
    type: Literal["ping"]
    v: Version
    id: MessageId | None = None


# ---- display -> server (/ws/display) -----------------------------------------------------------
class SubscribeMessage(_Message):
    """First message of a display connection; `last_seq` resumes after a reconnection."""

    type: Literal["subscribe"]
    v: Version
    id: MessageId | None = None
    session: int = Field(ge=1, le=MAX_INT)
    token: str = Field(min_length=1, max_length=128)
    last_seq: int | None = Field(default=None, ge=0, le=MAX_INT)


CaptureMessage = Annotated[
    JoinMessage | KeypointsMessage | RecalibrateMessage | LeaveMessage | PingMessage,
    Field(discriminator="type"),
]
DisplayMessage = Annotated[SubscribeMessage | PingMessage, Field(discriminator="type")]


# ---- server -> phone / display -----------------------------------------------------------------
class ErrorMessage(_Message):
    """Something was wrong with a message (`ref` is its id). `fatal` means the socket closes."""

    type: Literal["error"] = "error"
    v: Version = 1
    code: ErrorCode
    message: str
    detail: str | None = None
    ref: str | None = None
    fatal: bool = False


class Welcome(_Message):
    """Answer to `join`: the phone's place in the session and how to get it back."""

    type: Literal["welcome"] = "welcome"
    v: Version = 1
    session: int
    player: int
    participant: str
    camera: str
    game: str
    template: str | None
    resume_token: str
    resumed: bool
    grace_s: float
    max_frame_bytes: int


class Ack(_Message):
    """A keypoints/frame message was processed. `dropped` lists the frame numbers of this camera
    that were superseded by newer ones before the server got to them (newest-only policy)."""

    type: Literal["ack"] = "ack"
    v: Version = 1
    ref: str | None = None
    camera: str
    frame: int
    dropped: list[int] = Field(default_factory=list)
    dropped_total: int = 0


class Calibration(_Message):
    """T-pose calibration prompt while the player's body is being measured."""

    type: Literal["calibration"] = "calibration"
    v: Version = 1
    prompt: Literal["t_pose", "done"]
    message: str
    progress: float = Field(ge=0, le=1)


Angles = list[list[float | None]]  # (2 sides [left, right], 4 joint angles θ1..θ4), radians


# A 2D skeleton as the server sees it: 17 COCO-17 joints as [x, y, confidence] in pixels of the
# camera named by the frame, null for a joint that was not usable.
Skeleton = list[list[float] | None]


def skeleton(keypoints: Any) -> Skeleton | None:
    """Wire form of a (17, 3) array (NaN rows -> null), or None. Vectorised: it runs for every
    frame of every phone."""
    if keypoints is None:
        return None
    a = np.asarray(keypoints, dtype=float)
    usable = (np.isfinite(a[:, 0]) & np.isfinite(a[:, 1])).tolist()
    rows = np.column_stack((np.round(a[:, :2], 1), np.round(a[:, 2], 2))).tolist()
    return [row if ok else None for row, ok in zip(rows, usable, strict=True)]


class Feedback(_Message):
    """The player's live result for one processed frame."""

    type: Literal["feedback"] = "feedback"
    v: Version = 1
    camera: str
    frame: int
    t: float
    status: Literal["calibrating", "tracking", "no_person", "bad_input"]
    pose: str | None = None
    pose_confidence: float = 0.0
    angles: Angles | None = None
    problem: str | None = None
    keypoints: Skeleton | None = None
    repetitions: int | None = None  # the player's scored repetitions / game moves so far
    match: float | None = None  # the last one's movement match, 0-100 (docs/templates.md)


class Pong(_Message):
    type: Literal["pong"] = "pong"
    v: Version = 1
    ref: str | None = None
    server_time: float


class FrameRef(_Message):
    """Which capture message a player's state reflects (camera, frame number, its timestamp)."""

    camera: str
    frame: int
    t: float
    width: int | None = None  # the camera's image size, to draw `keypoints` (pixels) at any scale
    height: int | None = None


class CameraLink(_Message):
    """One of a player's phones as the server sees it: staff check each phone's link and mode."""

    id: str
    primary: bool = Field(description="the camera whose estimate the game plays with")
    connected: bool
    mode: Literal["keypoints", "pictures"] | None = Field(
        default=None, description="what the phone sends: its own keypoints, or pictures detected here"
    )


PlayerStatus = Literal["waiting", "calibrating", "tracking", "no_person", "bad_input", "left"]


class PlayerState(_Message):
    slot: int
    participant: str
    connected: bool
    status: PlayerStatus
    calibration_progress: float = 0.0
    pose: str | None = None
    pose_confidence: float = 0.0
    angles: Angles | None = None
    score: float | None = None
    exercises_done: int = 0
    last_frame: FrameRef | None = None
    keypoints: Skeleton | None = None  # the primary camera's latest 2D skeleton (see Skeleton)
    cameras: list[CameraLink] = Field(default_factory=list)


CoreEventKind = Literal[  # every room's (and the session's own `session_ended`)
    "player_joined",
    "player_left",
    "player_reconnected",
    "calibrated",
    "pose_changed",
    "exercise_started",
    "exercise_result",
    "session_ended",
]
GameEventKind = Literal[  # the game engine's and each game's (docs/games.md, docs/boccia.md)
    "phase_changed",
    "countdown",
    "round_started",
    "round_result",
    "game_over",
    "help_needed",
    "sitting_out",
    "player_paused",
    "player_resumed",
    "room_paused",
    "room_resumed",
    "input_rejected",
    "sync_result",
    "difficulty_changed",
    "gate_spawned",
    "gate_cue",
    "gate_passed",
    "gate_missed",
    "mole_up",
    "mole_hit",
    "mole_hid",
    "boccia_court",
    "boccia_court_failed",
    "boccia_turn",
    "boccia_throw",
    "boccia_ball_stopped",
    "boccia_ball_out",
    "boccia_ball_forfeited",
    "boccia_jack_replaced",
    "boccia_end_started",
    "boccia_end",
    "boccia_match",
    "boccia_paused",
    "boccia_resumed",
]
EventKind = CoreEventKind | GameEventKind
CORE_EVENT_KINDS = frozenset(get_args(CoreEventKind))


class RoomEvent(_Message):
    """Something that happened, numbered in order across the session (`seq` from 1, no gaps):
    every kind, of the session and of its game; a display resuming with `last_seq` gets all since.
    `data` is what its kind's model says (server/protocol/events.py; rooms check it as they emit)."""

    seq: int = Field(ge=1)
    kind: EventKind
    player: int | None = None
    data: dict[str, Any] = Field(default_factory=dict)

    @classmethod
    def __get_pydantic_json_schema__(cls, core: CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        return handler(TypeAdapter(TypedRoomEvent).core_schema)  # one object per kind, with its data


class _SchemaOf:
    """Annotation: document a field as `kind` (a union of models) while it stays a plain dict."""

    def __init__(self, kind: Any) -> None:
        self.kind = kind

    def __get_pydantic_json_schema__(self, core: CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        return handler(TypeAdapter(self.kind).core_schema)


class Snapshot(_Message):
    """The session's state at a steady rate, with the events since the previous snapshot."""

    type: Literal["snapshot"] = "snapshot"
    v: Version = 1
    session: int
    seq: int = Field(ge=1)
    t: float = Field(description="seconds since the live session started")
    game: str
    players: list[PlayerState]
    game_state: Annotated[dict[str, Any], _SchemaOf(AnyGameState)] = Field(
        default_factory=dict, description="the room's own state, one model per game (server/protocol/game_state.py)"
    )
    events: list[RoomEvent] = Field(default_factory=list)


class Subscribed(_Message):
    """Answer to `subscribe`; `replayed` says how many missed events follow in the next snapshot."""

    type: Literal["subscribed"] = "subscribed"
    v: Version = 1
    session: int
    game: str
    snapshot_hz: float
    grace_s: float
    replayed: int = 0
    join_codes: list[str] = Field(default_factory=list)  # one per player slot, for the lobby's QR codes
    player_names: list[str] = Field(default_factory=list)  # one per player slot, for the lobby before they join


ServerMessage = Annotated[
    ErrorMessage | Welcome | Ack | Calibration | Feedback | Pong | Snapshot | Subscribed,
    Field(discriminator="type"),
]

_CAPTURE = TypeAdapter(CaptureMessage)
_DISPLAY = TypeAdapter(DisplayMessage)
SERVER_ADAPTER: TypeAdapter = TypeAdapter(ServerMessage)
CAPTURE_TYPES = frozenset({"join", "keypoints", "recalibrate", "leave", "ping"})
DISPLAY_TYPES = frozenset({"subscribe", "ping"})
FRAME_HEADER_LIMIT = 4096


class ProtocolError(Exception):
    """A message that cannot be used; `fatal` ones close the socket with `close_code`."""

    def __init__(
        self, code: ErrorCode, detail: str | None = None, ref: str | None = None, close_code: int | None = None
    ):
        super().__init__(f"{code}: {detail or message_for(code)}")
        self.code = code
        self.detail = detail
        self.ref = ref
        self.close_code = close_code

    def to_message(self) -> ErrorMessage:
        return ErrorMessage(
            code=self.code,
            message=message_for(self.code),
            detail=self.detail,
            ref=self.ref,
            fatal=self.close_code is not None,
        )


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"]) or "message"
    return f"{where}: {err['msg']}"


def _decode_object(data: bytes | str) -> dict:
    try:
        # NaN/Infinity literals are accepted so that keypoints can be masked, not rejected.
        obj = json.loads(data)
    except (ValueError, RecursionError) as exc:
        # ValueError: not JSON, not UTF-8, or an integer of more than 4300 digits;
        # RecursionError: nesting deeper than the parser's stack (both are bad JSON to us).
        raise ProtocolError(ErrorCode.BAD_JSON, str(exc)[:200] or type(exc).__name__) from None
    if not isinstance(obj, dict):
        raise ProtocolError(ErrorCode.BAD_MESSAGE, "a message must be a JSON object")
    return obj


def _validate(obj: dict, adapter: TypeAdapter, types: frozenset[str]) -> Any:
    ref = obj.get("id") if isinstance(obj.get("id"), str) else None
    kind = obj.get("type")
    if not isinstance(kind, str) or kind not in types:  # a list or object is no type either
        raise ProtocolError(ErrorCode.UNKNOWN_TYPE, f"type {repr(kind)[:64]}; expected one of {sorted(types)}", ref)
    if obj.get("v") != PROTOCOL_VERSION:
        raise ProtocolError(
            ErrorCode.PROTOCOL_VERSION, f"got v={obj.get('v')!r}, this server speaks v={PROTOCOL_VERSION}", ref
        )
    try:
        return adapter.validate_python(obj)
    except ValidationError as exc:
        raise ProtocolError(ErrorCode.BAD_MESSAGE, _first_error(exc), ref) from None


def parse_capture(text: str | bytes) -> Any:
    """Parse a text message from a phone into one of the capture models, or raise ProtocolError."""
    msg = _validate(_decode_object(text), _CAPTURE, CAPTURE_TYPES)
    if isinstance(msg, KeypointsMessage) and not math.isfinite(msg.t):
        raise ProtocolError(ErrorCode.TIMESTAMP_NOT_FINITE, ref=msg.id)
    return msg


def parse_display(text: str | bytes) -> Any:
    return _validate(_decode_object(text), _DISPLAY, DISPLAY_TYPES)


def encode_frame(header: FrameHeader, jpeg: bytes) -> bytes:
    """Binary camera-picture message: u32 big-endian header length, JSON header, JPEG bytes."""
    head = header.model_dump_json(exclude_none=True).encode()
    return struct.pack(">I", len(head)) + head + jpeg


def decode_frame(data: bytes, max_frame_bytes: int) -> tuple[FrameHeader, bytes]:
    """Split and validate a binary camera-picture message; raise ProtocolError when unusable."""
    if len(data) < 4:
        raise ProtocolError(ErrorCode.FRAME_HEADER, "binary message shorter than its length prefix")
    (size,) = struct.unpack(">I", data[:4])
    if size == 0 or size > FRAME_HEADER_LIMIT or 4 + size > len(data):
        raise ProtocolError(ErrorCode.FRAME_HEADER, f"header length {size} is not plausible")
    obj = _decode_object(data[4 : 4 + size])
    if obj.get("type") != "frame":
        raise ProtocolError(ErrorCode.FRAME_HEADER, "binary messages must carry a 'frame' header")
    header = _validate(obj, TypeAdapter(FrameHeader), frozenset({"frame"}))
    jpeg = data[4 + size :]
    if len(jpeg) > max_frame_bytes:
        raise ProtocolError(ErrorCode.FRAME_TOO_LARGE, f"{len(jpeg)} bytes, limit {max_frame_bytes}", header.id)
    if not math.isfinite(header.t):
        raise ProtocolError(ErrorCode.TIMESTAMP_NOT_FINITE, ref=header.id)
    if jpeg[:3] != b"\xff\xd8\xff":
        raise ProtocolError(ErrorCode.FRAME_NOT_JPEG, ref=header.id)
    return header, jpeg


def dump(msg: BaseModel) -> str:
    """Server messages are strict JSON (no NaN): non-finite floats become null."""
    return json.dumps(_finite(msg.model_dump(mode="json", exclude_none=False)), separators=(",", ":"), allow_nan=False)


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
