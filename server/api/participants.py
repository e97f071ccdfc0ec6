"""Participants, their results and their progress per exercise (caregivers: assigned only)."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import select

from server.api.schemas import (
    ExerciseProgress,
    ParticipantIn,
    ParticipantOut,
    ParticipantPatch,
    ProgressPoint,
    ResultOut,
)
from server.auth import DB, AdminActor, CurrentActor, readable_participant, visible_participant_ids
from server.db import results as results_db
from server.db.models import Participant, utcnow

router = APIRouter(prefix="/api/participants", tags=["participants"])


@router.get("", response_model=list[ParticipantOut])
def list_participants(actor: CurrentActor,
                      db: DB) -> list:
    ids = visible_participant_ids(db, actor)
    return list(db.scalars(select(Participant).where(Participant.id.in_(ids))
                           .order_by(Participant.id)))


@router.post("", response_model=ParticipantOut, status_code=201)
def add_participant(body: ParticipantIn, actor: AdminActor,
                    db: DB) -> Participant:
    person = Participant(centre_id=actor.centre_id, display_name=body.display_name,
                         consent=body.consent, consent_at=utcnow() if body.consent else None)
    db.add(person)
    db.commit()
    return person


@router.get("/{participant_id}", response_model=ParticipantOut)
def get_participant(participant_id: int, actor: CurrentActor,
                    db: DB) -> Participant:
    return readable_participant(db, actor, participant_id)


@router.patch("/{participant_id}", response_model=ParticipantOut)
def update_participant(participant_id: int, body: ParticipantPatch,
                       actor: AdminActor,
                       db: DB) -> Participant:
    person = readable_participant(db, actor, participant_id)
    if body.display_name is not None:
        person.display_name = body.display_name
    if body.consent is not None and body.consent != person.consent:
        person.consent = body.consent
        person.consent_at = utcnow() if body.consent else None
    db.commit()
    return person


@router.get("/{participant_id}/results", response_model=list[ResultOut])
def participant_results(participant_id: int, actor: CurrentActor, db: DB,
                        template: str | None = None) -> list:
    person = readable_participant(db, actor, participant_id)
    return results_db.results_for_participant(db, person.id, template)


@router.get("/{participant_id}/progress", response_model=list[ExerciseProgress])
def participant_progress(participant_id: int, actor: CurrentActor,
                         db: DB) -> list[ExerciseProgress]:
    person = readable_participant(db, actor, participant_id)
    out = []
    for template, rows in sorted(results_db.progress(db, person.id).items()):
        out.append(ExerciseProgress(
            template=template, count=len(rows), best_dtw=min(r.dtw_score for r in rows),
            latest_dtw=rows[-1].dtw_score,
            points=[ProgressPoint(session_id=r.session_id, ended_at=r.ended_at,
                                  dtw_score=r.dtw_score, pose_accuracy=r.pose_accuracy,
                                  duration_s=r.duration_s) for r in rows]))
    return out
