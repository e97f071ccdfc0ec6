"""Request and response bodies of the REST API (the OpenAPI contract at /docs)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from fastapi import Path
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, computed_field, create_model

from server.api.passwords import acceptable_password
from server.protocol.records import (
    BocciaEndOutcome,
    BocciaThrowOutcome,
    ExerciseOutcome,
    SessionSummaryRecord,
    record_fields,
)

# Ids, offsets and seeds go to the database's Integer columns, 32-bit on PostgreSQL (SQLite's are
# 64-bit): anything bigger is refused (422), never an overflow or "integer out of range" (500).
DB_INT_MAX = 2**31 - 1
PathId = Annotated[int, Path(ge=0, le=DB_INT_MAX)]
RowId = Annotated[int, Field(ge=0, le=DB_INT_MAX)]
Seed = Annotated[int, Field(ge=0, le=DB_INT_MAX)]


def _utc(moment: datetime) -> datetime:
    """SQLite hands back naive datetimes; everything stored is UTC, so every time reads `…Z`."""
    return moment.replace(tzinfo=UTC) if moment.tzinfo is None else moment.astimezone(UTC)


UtcDatetime = Annotated[datetime, AfterValidator(_utc)]


def _printable(value: str) -> str:
    value = value.strip()
    if not value:
        raise ValueError("must not be blank")
    if any(ord(c) < 32 or ord(c) == 127 for c in value):
        raise ValueError("must not contain control characters")
    return value


def _note_text(value: str) -> str:
    """A note keeps its line breaks (as \\n, whatever the browser sent) and tabs; other control
    characters and blank notes are refused."""
    value = value.replace("\r\n", "\n").replace("\r", "\n").strip()
    if not value:
        raise ValueError("must not be blank")
    if any((ord(c) < 32 and c not in "\n\t") or ord(c) == 127 for c in value):
        raise ValueError("must not contain control characters")
    return value


Name = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_printable)]
Role = Literal["admin", "caregiver"]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Out(BaseModel):
    model_config = ConfigDict(from_attributes=True)


def record_schema(
    record: type, omit: tuple[str, ...] = (), types: dict[str, Any] | None = None, row_id: bool = True
) -> Any:
    """A response body with the fields of a `protocol.records` record, in its order, after the
    row's `id` (unless not `row_id`): times read as UTC, a field's `doc` is its description, `types`
    replaces a field's type, `omit` leaves fields out. Typed `Any` for mypy (subclass it:
    `class XOut(_XFields)`)."""
    fields: dict[str, Any] = {"id": (int, ...)} if row_id else {}
    for f in record_fields(record):
        if f.name in omit:
            continue
        kind = (types or {}).get(f.name) or (UtcDatetime if f.type is datetime else f.type)
        default = None if f.has_default else ...
        fields[f.name] = (kind | None if f.optional else kind, Field(default, description=f.metadata.get("doc")))
    return create_model(f"{record.__name__}Fields", __base__=_Out, **fields)


class ErrorDetail(BaseModel):
    code: str = Field(description="stable, for programs (docs/server.md lists them)")
    message: str = Field(description="an English sentence, for people")
    errors: list[dict[str, Any]] | None = Field(None, description="422 only: which fields, and why (no input echoed)")


class ErrorOut(BaseModel):
    """Every refusal of the API: `{"detail": {"code": …, "message": …}}`."""

    detail: ErrorDetail


REFUSALS = {
    400: "the request body could not be read",
    401: "not signed in, or the sign-in expired (code token_invalid)",
    403: "this account's role may not do this (code forbidden)",
    404: "no such row among the ones this account may see",
    409: "conflicts with the current state (e.g. username_taken, session_not_live)",
    422: "invalid request (invalid_request: which fields, no input echoed; or a game's own code)",
    429: "too many refused sign-ins; see Retry-After",
    500: "an unexpected error (logged)",
    503: "the database is unavailable for a moment; see Retry-After",
}


def refusals(*codes: int) -> dict[int | str, dict[str, Any]]:
    """`responses=` for FastAPI: these statuses, each with the error shape."""
    return {code: {"model": ErrorOut, "description": REFUSALS[code]} for code in codes}


class TokenOut(BaseModel):
    access_token: str
    token_type: Literal["bearer"] = "bearer"
    expires_in: int


class CentreOut(_Out):
    id: int
    name: str


class StaffIn(_In):
    username: Annotated[str, Field(min_length=3, max_length=100, pattern=r"^[A-Za-z0-9_.@-]+$")]
    display_name: Name
    password: Annotated[str, Field(min_length=8, max_length=256), AfterValidator(acceptable_password)]
    role: Role


class StaffOut(_Out):
    id: int
    centre_id: int
    username: str
    display_name: str
    role: Role


class ParticipantIn(_In):
    display_name: Name
    consent: bool = False


class ParticipantPatch(_In):
    display_name: Name | None = None
    consent: bool | None = None


class ParticipantOut(_Out):
    id: int
    centre_id: int
    display_name: str
    consent: bool
    consent_at: UtcDatetime | None
    calibration: dict | None


class SessionIn(_In):
    game: Annotated[str, Field(min_length=1, max_length=50)] = "exercise"
    template: Annotated[str | None, Field(max_length=100)] = None
    participants: Annotated[list[RowId], Field(min_length=1, max_length=32)]
    seed: Seed | None = None
    # Game settings, e.g. {"tempo_bpm": 60} (docs/games.md lists each game's); checked on creation.
    options: Annotated[dict[str, Any] | None, Field(max_length=20)] = None


class PlayerOut(BaseModel):
    slot: int
    participant_id: int
    display_name: str
    join_code: str
    join_code_expires_at: UtcDatetime
    join_url: str


class SessionOut(BaseModel):
    id: int
    game: str
    template: str | None
    seed: int
    options: dict[str, Any] | None = None
    status: str
    created_at: UtcDatetime
    ended_at: UtcDatetime | None
    players: list[PlayerOut]
    display_url: str


class SessionCreated(SessionOut):
    display_token: str = Field(description="shown once; the display subscribes with it")


Bounds = Annotated[list[float], Field(min_length=2, max_length=2)]


class ArmRange(BaseModel):
    """[min, max] in degrees of each angle over an exercise (5th / 95th percentile); None when the
    angle was tracked in too few frames."""

    theta2: Bounds | None = None
    theta3: Bounds | None = None
    theta4: Bounds | None = None


class RangeOfMotion(BaseModel):
    left: ArmRange
    right: ArmRange


MATCH_DESCRIPTION = (
    "movement match 0-100 (100: the template's movement, 0: standing still; "
    "docs/templates.md); None for results stored before it existed"
)


def movement_match(quality: float | None) -> float | None:
    """The 0-100 movement match of a stored result (its `quality` column holds match / 100)."""
    return None if quality is None else round(100.0 * quality, 1)


_ResultFields: Any = record_schema(
    ExerciseOutcome, omit=("round", "reaction_time_s", "quality"), types={"range_of_motion": RangeOfMotion}
)


class ResultOut(_ResultFields):
    """One repetition; `dtw_score` is the thesis's DTW distance (lower is better), for researchers."""

    quality: float | None = Field(None, exclude=True)

    # mypy does not support decorators over @property; pydantic documents this ignore for computed_field
    @computed_field(description=MATCH_DESCRIPTION)  # type: ignore[prop-decorator]
    @property
    def movement_match(self) -> float | None:
        return movement_match(self.quality)


class ProgressPoint(BaseModel):
    session_id: int
    ended_at: UtcDatetime
    dtw_score: float
    movement_match: float | None = Field(None, description=MATCH_DESCRIPTION)
    pose_accuracy: float | None
    duration_s: float
    range_of_motion: RangeOfMotion | None = None


class ExerciseProgress(BaseModel):
    template: str
    count: int
    best_dtw: float
    latest_dtw: float
    best_match: float | None = None
    latest_match: float | None = None
    points: list[ProgressPoint]


NoteText = Annotated[str, Field(min_length=1, max_length=2000), AfterValidator(_note_text)]


class NoteIn(_In):
    text: NoteText


class NoteOut(_Out):
    id: int
    participant_id: int
    author_id: int | None
    author_name: str | None = Field(description="the author's display name; None once the account is gone")
    text: str
    created_at: UtcDatetime


_SummaryFields: Any = record_schema(SessionSummaryRecord, row_id=False)


class SummaryOut(_SummaryFields):
    """A session's summary (`protocol.records.SessionSummaryRecord`)."""


_ThrowFields: Any = record_schema(BocciaThrowOutcome)
_EndFields: Any = record_schema(BocciaEndOutcome)


class BocciaThrowOut(_ThrowFields):
    """One boccia throw (`protocol.records.BocciaThrowOutcome`)."""


class BocciaEndOut(_EndFields):
    """One boccia end (`protocol.records.BocciaEndOutcome`)."""


class BocciaResultsOut(BaseModel):
    throws: list[BocciaThrowOut]
    ends: list[BocciaEndOut]
