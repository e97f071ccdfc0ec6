"""Exercise results (written the moment an exercise ends), session summaries, progress queries."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.db.models import BocciaEnd, BocciaThrow, ExerciseResult, SessionSummary, SyncResult
from server.protocol.records import (
    BocciaEndOutcome,
    BocciaThrowOutcome,
    ExerciseOutcome,
    Outcome,
    SyncOutcome,
)

_ROWS: dict[type, type[ExerciseResult | SyncResult | BocciaThrow | BocciaEnd]] = {
    ExerciseOutcome: ExerciseResult,
    SyncOutcome: SyncResult,
    BocciaThrowOutcome: BocciaThrow,
    BocciaEndOutcome: BocciaEnd,
}


def record_result(db: Session, outcome: Outcome) -> int:
    row = _ROWS[type(outcome)](**outcome.__dict__)
    db.add(row)
    db.commit()
    return row.id


def write_summary(db: Session, session_id: int, players: int, duration_s: float) -> SessionSummary:
    """Summarise a session from the results stored for it (idempotent: replaces an older one)."""
    count, mean = db.execute(
        select(func.count(ExerciseResult.id), func.avg(ExerciseResult.dtw_score)).where(
            ExerciseResult.session_id == session_id
        )
    ).one()
    summary = db.get(SessionSummary, session_id) or SessionSummary(session_id=session_id)
    summary.players = players
    summary.exercises = int(count)
    summary.mean_dtw = float(mean) if mean is not None else None
    summary.duration_s = duration_s
    db.add(summary)
    db.commit()
    return summary


def results_for_participant(db: Session, participant_id: int, template: str | None = None) -> list[ExerciseResult]:
    query = select(ExerciseResult).where(ExerciseResult.participant_id == participant_id)
    if template is not None:
        query = query.where(ExerciseResult.template == template)
    return list(db.scalars(query.order_by(ExerciseResult.ended_at, ExerciseResult.id)))


def results_for_session(db: Session, session_id: int) -> list[ExerciseResult]:
    return list(
        db.scalars(select(ExerciseResult).where(ExerciseResult.session_id == session_id).order_by(ExerciseResult.id))
    )


def boccia_for_session(db: Session, session_id: int) -> tuple[list[BocciaThrow], list[BocciaEnd]]:
    """A boccia session's throws and ends, in the order they were played."""
    throws = db.scalars(
        select(BocciaThrow)
        .where(BocciaThrow.session_id == session_id)
        .order_by(BocciaThrow.end_no, BocciaThrow.throw_no, BocciaThrow.id)
    )
    ends = db.scalars(select(BocciaEnd).where(BocciaEnd.session_id == session_id).order_by(BocciaEnd.end_no))
    return list(throws), list(ends)


def boccia_throws_for_participant(db: Session, participant_id: int) -> list[BocciaThrow]:
    return list(
        db.scalars(
            select(BocciaThrow)
            .where(BocciaThrow.participant_id == participant_id)
            .order_by(BocciaThrow.created_at, BocciaThrow.id)
        )
    )


def progress(db: Session, participant_id: int) -> dict[str, list[ExerciseResult]]:
    """A participant's results per exercise template, oldest first."""
    per_template: dict[str, list[ExerciseResult]] = {}
    for row in results_for_participant(db, participant_id):
        per_template.setdefault(row.template, []).append(row)
    return per_template
