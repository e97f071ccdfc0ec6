"""The records Taiso keeps, as the rooms report them: a finished exercise, two players'
synchronisation over a round, a boccia throw and a boccia end. Games build them, `db/` stores each
as one row, and the API and the dashboard read them back; they live in this low layer so that a room
never imports the database to report what happened (docs/architecture.md, "Layers")."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime


def utcnow() -> datetime:
    """The time a record is stamped with (timezone-aware UTC); one function, so that tests can
    backdate what a room records (tests/e2e/dashboard_seed.py)."""
    return datetime.now(UTC)


@dataclass(frozen=True)
class ExerciseOutcome:
    """A finished exercise as the room reports it; becomes one `exercise_results` row."""

    session_id: int
    participant_id: int
    template: str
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
    ball: str
    distance_m: float | None
    created_at: datetime


@dataclass(frozen=True)
class BocciaEndOutcome:
    """The score of one boccia end; becomes one `boccia_ends` row (no winner: nobody scored, or a tie)."""

    session_id: int
    end_no: int
    winner_participant_id: int | None
    points: int
    created_at: datetime
    winner_side: str | None = None  # "red" or "blue" (one player alone plays both)


Outcome = ExerciseOutcome | SyncOutcome | BocciaThrowOutcome | BocciaEndOutcome
