"""Exercise results (written the moment an exercise ends), session summaries, progress queries."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.db.models import BocciaEnd, BocciaThrow, ExerciseResult, SessionSummary, SyncResult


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
_ROWS: dict[type, type[ExerciseResult | SyncResult | BocciaThrow | BocciaEnd]] = {
    ExerciseOutcome: ExerciseResult, SyncOutcome: SyncResult, BocciaThrowOutcome: BocciaThrow,
    BocciaEndOutcome: BocciaEnd}


def record_result(db: Session, outcome: Outcome) -> int:
    row = _ROWS[type(outcome)](**outcome.__dict__)
    db.add(row)
    db.commit()
    return row.id


def write_summary(db: Session, session_id: int, players: int, duration_s: float) -> SessionSummary:
    """Summarise a session from the results stored for it (idempotent: replaces an older one)."""
    count, mean = db.execute(
        select(func.count(ExerciseResult.id), func.avg(ExerciseResult.dtw_score))
        .where(ExerciseResult.session_id == session_id)).one()
    summary = db.get(SessionSummary, session_id) or SessionSummary(session_id=session_id)
    summary.players = players
    summary.exercises = int(count)
    summary.mean_dtw = float(mean) if mean is not None else None
    summary.duration_s = duration_s
    db.add(summary)
    db.commit()
    return summary


def results_for_participant(db: Session, participant_id: int,
                            template: str | None = None) -> list[ExerciseResult]:
    query = select(ExerciseResult).where(ExerciseResult.participant_id == participant_id)
    if template is not None:
        query = query.where(ExerciseResult.template == template)
    return list(db.scalars(query.order_by(ExerciseResult.ended_at, ExerciseResult.id)))


def results_for_session(db: Session, session_id: int) -> list[ExerciseResult]:
    return list(db.scalars(select(ExerciseResult).where(ExerciseResult.session_id == session_id)
                           .order_by(ExerciseResult.id)))


def boccia_for_session(db: Session, session_id: int) -> tuple[list[BocciaThrow], list[BocciaEnd]]:
    """A boccia session's throws and ends, in the order they were played."""
    throws = db.scalars(select(BocciaThrow).where(BocciaThrow.session_id == session_id)
                        .order_by(BocciaThrow.end_no, BocciaThrow.throw_no, BocciaThrow.id))
    ends = db.scalars(select(BocciaEnd).where(BocciaEnd.session_id == session_id).order_by(BocciaEnd.end_no))
    return list(throws), list(ends)


def boccia_throws_for_participant(db: Session, participant_id: int) -> list[BocciaThrow]:
    return list(db.scalars(select(BocciaThrow).where(BocciaThrow.participant_id == participant_id)
                           .order_by(BocciaThrow.created_at, BocciaThrow.id)))


def progress(db: Session, participant_id: int) -> dict[str, list[ExerciseResult]]:
    """A participant's results per exercise template, oldest first."""
    per_template: dict[str, list[ExerciseResult]] = {}
    for row in results_for_participant(db, participant_id):
        per_template.setdefault(row.template, []).append(row)
    return per_template
