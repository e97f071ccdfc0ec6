"""The records Taiso keeps, as the rooms report them: a finished exercise, two players'
synchronisation over a round, a boccia throw and a boccia end. Games build them, `db/` stores each
as one row, and the API and the dashboard read them back; they live in this low layer so that a room
never imports the database to report what happened (docs/architecture.md, "Layers"). A session's
summary and a day's visitor counts, which the server makes itself, are defined here too.

Each record's fields are defined here once: the table's columns (`db.models.record_columns`), the
API's response bodies (`api.schemas.record_schema`), the dashboard's result rows and the CSV columns
are made from `record_fields`. A string field says its `max_length` (the column's width), a field
may say its `doc` (the API's description).
"""

from __future__ import annotations

import dataclasses
import types
from dataclasses import dataclass, field
from datetime import UTC, date, datetime
from typing import Any, NamedTuple, get_type_hints


def utcnow() -> datetime:
    """The time a record is stamped with (timezone-aware UTC); one function, so that tests can
    backdate what a room records (tests/e2e/dashboard_seed.py)."""
    return datetime.now(UTC)


@dataclass(frozen=True)
class ExerciseOutcome:
    """A finished exercise as the room reports it; becomes one `exercise_results` row."""

    session_id: int
    participant_id: int
    template: str = field(metadata={"max_length": 100})
    dtw_score: float
    pose_accuracy: float | None
    duration_s: float
    frames: int
    started_at: datetime
    ended_at: datetime
    round: int | None = None  # games only
    reaction_time_s: float | None = None
    quality: float | None = None
    # degrees, {"left": {"theta2": [min, max], ...}, "right": ...} (server/estimation/range_of_motion.py)
    range_of_motion: dict | None = None


@dataclass(frozen=True)
class SyncOutcome:
    """Two players' synchronisation over a round; becomes one `sync_results` row."""

    session_id: int
    participant_a: int
    participant_b: int
    round: int
    correlation: float | None
    lag_s: float | None
    angle_dtw: float | None
    beat_locking_a: float | None
    beat_locking_b: float | None


@dataclass(frozen=True)
class BocciaThrowOutcome:
    """One boccia ball where it stopped; becomes one `boccia_throws` row (distance None: dead)."""

    session_id: int
    participant_id: int
    end_no: int
    throw_no: int
    ball: str = field(metadata={"max_length": 20})
    distance_m: float | None = field(metadata={"doc": "where the ball stopped from the jack; None: off the court"})
    created_at: datetime


@dataclass(frozen=True)
class BocciaEndOutcome:
    """The score of one boccia end; becomes one `boccia_ends` row (no winner: nobody scored, or a tie)."""

    session_id: int
    end_no: int
    winner_participant_id: int | None = field(
        metadata={"doc": "whose ball was closest on the winning side; None: a tie"}
    )
    winner_side: str | None = field(
        default=None,
        kw_only=True,
        metadata={"max_length": 8, "doc": '"red" or "blue" (one player alone plays both); None: a tie'},
    )
    points: int
    created_at: datetime


Outcome = ExerciseOutcome | SyncOutcome | BocciaThrowOutcome | BocciaEndOutcome


@dataclass(frozen=True)
class SessionSummaryRecord:
    """A session's summary from its stored results; one `session_summaries` row per session."""

    session_id: int
    players: int
    exercises: int
    mean_dtw: float | None
    duration_s: float
    created_at: datetime


@dataclass(frozen=True)
class VisitorCount:
    """How many people came to a centre's play area on a day, and how many of them stayed long
    enough to be "interested" (counts only); one `visitor_days` row per centre and day."""

    day: date
    visitors: int
    interested: int


class RecordField(NamedTuple):
    """One field of a record: its name, its type without `None`, whether it may be None, whether
    it has a default (None), and its metadata (`max_length`, `doc`)."""

    name: str
    type: Any
    optional: bool
    has_default: bool
    metadata: dict[str, Any]


def record_fields(record: type) -> list[RecordField]:
    """A record's fields in their order (the order of the table, the API's JSON and the CSV)."""
    hints = get_type_hints(record)
    out = []
    for f in dataclasses.fields(record):
        kind = hints[f.name]
        members = [t for t in getattr(kind, "__args__", ()) if t is not type(None)]
        optional = isinstance(kind, types.UnionType) and len(members) < len(kind.__args__)
        out.append(
            RecordField(
                f.name,
                members[0] if optional else kind,
                optional,
                f.default is not dataclasses.MISSING,
                dict(f.metadata),
            )
        )
    return out
