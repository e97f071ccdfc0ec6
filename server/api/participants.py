"""Participants, their results, their progress per exercise and the notes staff keep about them
(caregivers: assigned only)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from sqlalchemy import select

from server.api.schemas import (
    DB_INT_MAX,
    BocciaThrowOut,
    ExerciseProgress,
    NoteIn,
    NoteOut,
    ParticipantIn,
    ParticipantOut,
    ParticipantPatch,
    PathId,
    ProgressPoint,
    RangeOfMotion,
    ResultOut,
    movement_match,
    refusals,
)
from server.auth import DB, AdminActor, CurrentActor, readable_participant, visible_participant_ids
from server.db import results as results_db
from server.db.models import CaregiverNote, Participant, Staff, utcnow

router = APIRouter(prefix="/api/participants", tags=["participants"], responses=refusals(401, 403, 404))


@router.get("", response_model=list[ParticipantOut])
def list_participants(actor: CurrentActor, db: DB) -> list:
    ids = visible_participant_ids(db, actor)
    return list(db.scalars(select(Participant).where(Participant.id.in_(ids)).order_by(Participant.id)))


@router.post("", response_model=ParticipantOut, status_code=201)
def add_participant(body: ParticipantIn, actor: AdminActor, db: DB) -> Participant:
    person = Participant(
        centre_id=actor.centre_id,
        display_name=body.display_name,
        consent=body.consent,
        consent_at=utcnow() if body.consent else None,
    )
    db.add(person)
    db.commit()
    return person


@router.get("/{participant_id}", response_model=ParticipantOut)
def get_participant(participant_id: PathId, actor: CurrentActor, db: DB) -> Participant:
    return readable_participant(db, actor, participant_id)


@router.patch("/{participant_id}", response_model=ParticipantOut)
def update_participant(participant_id: PathId, body: ParticipantPatch, actor: AdminActor, db: DB) -> Participant:
    person = readable_participant(db, actor, participant_id)
    if body.display_name is not None:
        person.display_name = body.display_name
    if body.consent is not None and body.consent != person.consent:
        person.consent = body.consent
        person.consent_at = utcnow() if body.consent else None
    db.commit()
    return person


@router.get("/{participant_id}/results", response_model=list[ResultOut])
def participant_results(participant_id: PathId, actor: CurrentActor, db: DB, template: str | None = None) -> list:
    person = readable_participant(db, actor, participant_id)
    return results_db.results_for_participant(db, person.id, template)


@router.get("/{participant_id}/boccia-throws", response_model=list[BocciaThrowOut])
def participant_boccia_throws(participant_id: PathId, actor: CurrentActor, db: DB) -> list:
    """Every boccia throw of this participant, oldest first (distance None: off the court)."""
    person = readable_participant(db, actor, participant_id)
    return results_db.boccia_throws_for_participant(db, person.id)


@router.get("/{participant_id}/progress", response_model=list[ExerciseProgress])
def participant_progress(participant_id: PathId, actor: CurrentActor, db: DB) -> list[ExerciseProgress]:
    person = readable_participant(db, actor, participant_id)
    out = []
    for template, rows in sorted(results_db.progress(db, person.id).items()):
        out.append(
            ExerciseProgress(
                template=template,
                count=len(rows),
                best_dtw=min(r.dtw_score for r in rows),
                latest_dtw=rows[-1].dtw_score,
                best_match=max((m for r in rows if (m := movement_match(r.quality)) is not None), default=None),
                latest_match=movement_match(rows[-1].quality),
                points=[
                    ProgressPoint(
                        session_id=r.session_id,
                        ended_at=r.ended_at,
                        dtw_score=r.dtw_score,
                        movement_match=movement_match(r.quality),
                        pose_accuracy=r.pose_accuracy,
                        duration_s=r.duration_s,
                        range_of_motion=None
                        if r.range_of_motion is None
                        else RangeOfMotion.model_validate(r.range_of_motion),
                    )
                    for r in rows
                ],
            )
        )
    return out


def _note_out(note: CaregiverNote, author: Staff | None) -> NoteOut:
    return NoteOut(
        id=note.id,
        participant_id=note.participant_id,
        author_id=note.author_id,
        author_name=author.display_name if author else None,
        text=note.text,
        created_at=note.created_at,
    )


@router.get("/{participant_id}/notes", response_model=list[NoteOut])
def notes(
    participant_id: PathId,
    actor: CurrentActor,
    db: DB,
    offset: Annotated[int, Query(ge=0, le=DB_INT_MAX)] = 0,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
) -> list[NoteOut]:
    """Notes about the participant, newest first; readable by whoever may read the participant."""
    person = readable_participant(db, actor, participant_id)
    rows = db.execute(
        select(CaregiverNote, Staff)
        .outerjoin(Staff, Staff.id == CaregiverNote.author_id)
        .where(CaregiverNote.participant_id == person.id)
        .order_by(CaregiverNote.created_at.desc(), CaregiverNote.id.desc())
        .offset(offset)
        .limit(limit)
    ).all()
    return [_note_out(note, author) for note, author in rows]


@router.post("/{participant_id}/notes", response_model=NoteOut, status_code=201)
def add_note(participant_id: PathId, body: NoteIn, actor: CurrentActor, db: DB) -> NoteOut:
    """A dated note by the signed-in staff member; the text is stored as written (shown escaped)."""
    person = readable_participant(db, actor, participant_id)
    note = CaregiverNote(participant_id=person.id, author_id=actor.staff.id, text=body.text)
    db.add(note)
    db.commit()
    return _note_out(note, actor.staff)
