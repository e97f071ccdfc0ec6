"""SQLAlchemy 2 models: centres, staff, participants, sessions, players, results, summaries.

Every row that holds personal data hangs off a centre, so that access checks are one join away.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from datetime import date, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    Date,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from server.protocol.records import (
    BocciaEndOutcome,
    BocciaThrowOutcome,
    ExerciseOutcome,
    SessionSummaryRecord,
    SyncOutcome,
    VisitorCount,
    record_fields,
    utcnow,  # the stamp of every row's time (re-exported for db callers)
)


def token_digest(token: str) -> str:
    """What a table stores instead of a bearer or display token: its SHA-256, hex."""
    return hashlib.sha256(token.encode()).hexdigest()


class Base(DeclarativeBase):
    pass


_SQL_TYPES: dict[type, Callable[[], Any]] = {
    int: Integer,
    float: Float,
    datetime: lambda: DateTime(timezone=True),
    date: Date,
    dict: JSON,
}


def record_columns(
    record: type,
    references: dict[str, str],
    indexed: tuple[str, ...] = (),
    stamped: tuple[str, ...] = (),
    primary: str | None = None,
) -> Any:
    """A mixin with one column per field of a `protocol.records` record, so that a table's columns
    are its record's fields (type, nullability, string width) and nothing else: `references` names
    the foreign keys (deleted with the row they point to), `indexed` the indexed columns, `stamped`
    the times that default to now, `primary` a field that is the primary key. Typed `Any` for mypy:
    the columns are made here, not written."""
    columns: dict[str, Any] = {}
    for f in record_fields(record):
        kind = String(f.metadata["max_length"]) if f.type is str else _SQL_TYPES[f.type]()
        keys = [ForeignKey(references[f.name], ondelete="CASCADE")] if f.name in references else []
        extra: dict[str, Any] = {"default": utcnow} if f.name in stamped else {}
        if f.name == primary:
            extra["primary_key"] = True
        columns[f.name] = mapped_column(kind, *keys, nullable=f.optional, index=f.name in indexed or None, **extra)
    return type(f"{record.__name__}Columns", (), columns)


_SESSION = {"session_id": "sessions.id"}
_PLAYER = {**_SESSION, "participant_id": "participants.id"}


class Centre(Base):
    __tablename__ = "centres"
    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Staff(Base):
    __tablename__ = "staff"
    # Unique per centre only (0005): another centre's names are none of an admin's business.
    __table_args__ = (UniqueConstraint("centre_id", "username", name="uq_staff_centre_username"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    centre_id: Mapped[int] = mapped_column(ForeignKey("centres.id", ondelete="CASCADE"), index=True)
    username: Mapped[str] = mapped_column(String(100), index=True)
    display_name: Mapped[str] = mapped_column(String(200))
    password_hash: Mapped[str] = mapped_column(String(255))
    role: Mapped[str] = mapped_column(String(20))  # "admin" | "caregiver"
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class AuthToken(Base):
    """Bearer tokens of logged-in staff; only the SHA-256 of the token is stored."""

    __tablename__ = "auth_tokens"
    id: Mapped[int] = mapped_column(primary_key=True)
    staff_id: Mapped[int] = mapped_column(ForeignKey("staff.id", ondelete="CASCADE"), index=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class Participant(Base):
    __tablename__ = "participants"
    id: Mapped[int] = mapped_column(primary_key=True)
    centre_id: Mapped[int] = mapped_column(ForeignKey("centres.id", ondelete="CASCADE"), index=True)
    display_name: Mapped[str] = mapped_column(String(200))
    consent: Mapped[bool] = mapped_column(Boolean, default=False)
    consent_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    # Body calibration from the T-pose (limb lengths per side, in the camera's units).
    calibration: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Assignment(Base):
    """A caregiver may read the participants assigned to them, and only those."""

    __tablename__ = "assignments"
    staff_id: Mapped[int] = mapped_column(ForeignKey("staff.id", ondelete="CASCADE"), primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"), primary_key=True)


class GameSession(Base):
    __tablename__ = "sessions"
    id: Mapped[int] = mapped_column(primary_key=True)
    centre_id: Mapped[int] = mapped_column(ForeignKey("centres.id", ondelete="CASCADE"), index=True)
    created_by: Mapped[int | None] = mapped_column(ForeignKey("staff.id", ondelete="SET NULL"), nullable=True)
    game: Mapped[str] = mapped_column(String(50))
    template: Mapped[str | None] = mapped_column(String(100), nullable=True)
    seed: Mapped[int] = mapped_column(Integer, default=0)
    options: Mapped[dict | None] = mapped_column(JSON, nullable=True)  # game settings (tempo, rounds, ...)
    status: Mapped[str] = mapped_column(String(20), default="open")  # open | ended
    display_token_hash: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    ended_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    players: Mapped[list[SessionPlayer]] = relationship(
        back_populates="session", order_by="SessionPlayer.slot", cascade="all, delete-orphan"
    )


class SessionPlayer(Base):
    """A player slot; its join code lets exactly one player's phones into this session."""

    __tablename__ = "session_players"
    __table_args__ = (UniqueConstraint("session_id", "slot"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    slot: Mapped[int] = mapped_column(Integer)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"))
    join_code: Mapped[str] = mapped_column(String(6), index=True)
    join_code_expires_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    session: Mapped[GameSession] = relationship(back_populates="players")
    participant: Mapped[Participant] = relationship()


_ExerciseColumns: Any = record_columns(ExerciseOutcome, _PLAYER, indexed=("session_id", "participant_id", "template"))
_SyncColumns: Any = record_columns(
    SyncOutcome, {**_SESSION, "participant_a": "participants.id", "participant_b": "participants.id"}, ("session_id",)
)


class ExerciseResult(_ExerciseColumns, Base):
    """One scored exercise of one participant, written as soon as the exercise ends (fields:
    `protocol.records.ExerciseOutcome`)."""

    __tablename__ = "exercise_results"
    id: Mapped[int] = mapped_column(primary_key=True)


class SyncResult(_SyncColumns, Base):
    """Two players' rhythm-motion synchronisation over one round of a two-player game (fields:
    `protocol.records.SyncOutcome`)."""

    __tablename__ = "sync_results"
    id: Mapped[int] = mapped_column(primary_key=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


_SummaryColumns: Any = record_columns(SessionSummaryRecord, _SESSION, stamped=("created_at",), primary="session_id")


class SessionSummary(_SummaryColumns, Base):
    """A session's summary (fields: `protocol.records.SessionSummaryRecord`)."""

    __tablename__ = "session_summaries"


class CaregiverNote(Base):
    """A caregiver's or staff member's dated note about a participant (read with the participant's rules)."""

    __tablename__ = "caregiver_notes"
    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id", ondelete="CASCADE"), index=True)
    author_id: Mapped[int | None] = mapped_column(ForeignKey("staff.id", ondelete="SET NULL"), nullable=True)
    text: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


_ThrowColumns: Any = record_columns(
    BocciaThrowOutcome, _PLAYER, indexed=("session_id", "participant_id"), stamped=("created_at",)
)
_EndColumns: Any = record_columns(
    BocciaEndOutcome,
    {**_SESSION, "winner_participant_id": "participants.id"},
    indexed=("session_id",),
    stamped=("created_at",),
)


class BocciaThrow(_ThrowColumns, Base):
    """One boccia throw: where the ball stopped relative to the jack (fields:
    `protocol.records.BocciaThrowOutcome`)."""

    __tablename__ = "boccia_throws"
    id: Mapped[int] = mapped_column(primary_key=True)


class BocciaEnd(_EndColumns, Base):
    """The score of one boccia end (fields: `protocol.records.BocciaEndOutcome`)."""

    __tablename__ = "boccia_ends"
    id: Mapped[int] = mapped_column(primary_key=True)


class DepthWatcher(Base):
    """A depth camera watching a centre's play area (`taiso depth watch`); it reports with a token
    staff issued, of which only the SHA-256 is stored."""

    __tablename__ = "depth_watchers"
    id: Mapped[int] = mapped_column(primary_key=True)
    centre_id: Mapped[int] = mapped_column(ForeignKey("centres.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(100))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    last_report_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


_VisitorColumns: Any = record_columns(VisitorCount, {})


class VisitorDay(_VisitorColumns, Base):
    """A centre's visitor counts of a day, its time zone (fields: `protocol.records.VisitorCount`).
    Counts only: nothing about who they were."""

    __tablename__ = "visitor_days"
    __table_args__ = (UniqueConstraint("centre_id", "day", name="uq_visitor_days_centre_day"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    centre_id: Mapped[int] = mapped_column(ForeignKey("centres.id", ondelete="CASCADE"), index=True)
