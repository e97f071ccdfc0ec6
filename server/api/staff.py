"""Staff accounts and caregiver assignments; admins only, always within their own centre."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Response, status
from sqlalchemy import select
from sqlalchemy.orm import Session

from server.api.schemas import ParticipantOut, PathId, StaffIn, StaffOut, refusals
from server.auth import DB, Actor, AdminActor, hash_password, not_found
from server.db.models import Assignment, Participant, Staff

router = APIRouter(prefix="/api/staff", tags=["staff"], responses=refusals(401, 403, 404, 409))


def create_staff(db: Session, centre_id: int, body: StaffIn) -> Staff:
    """A staff account; its user name must be free in this centre only (what other centres use is
    not told: no 409 there, migration 0005)."""
    if db.scalar(select(Staff.id).where(Staff.centre_id == centre_id, Staff.username == body.username)) is not None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={"code": "username_taken", "message": "This user name is already in use in your centre."},
        )
    staff = Staff(
        centre_id=centre_id,
        username=body.username,
        display_name=body.display_name,
        password_hash=hash_password(body.password),
        role=body.role,
    )
    db.add(staff)
    db.commit()
    return staff


def _own_staff(db: Session, actor: Actor, staff_id: int) -> Staff:
    staff = db.get(Staff, staff_id)
    if staff is None or staff.centre_id != actor.centre_id:
        raise not_found("staff")
    return staff


@router.get("", response_model=list[StaffOut])
def list_staff(actor: AdminActor, db: DB) -> list:
    return list(db.scalars(select(Staff).where(Staff.centre_id == actor.centre_id).order_by(Staff.id)))


@router.post("", response_model=StaffOut, status_code=201)
def add_staff(body: StaffIn, actor: AdminActor, db: DB) -> Staff:
    return create_staff(db, actor.centre_id, body)


@router.get("/{staff_id}/participants", response_model=list[ParticipantOut])
def assigned(staff_id: PathId, actor: AdminActor, db: DB) -> list:
    staff = _own_staff(db, actor, staff_id)
    return list(
        db.scalars(
            select(Participant)
            .join(Assignment, Assignment.participant_id == Participant.id)
            .where(Assignment.staff_id == staff.id)
            .order_by(Participant.id)
        )
    )


@router.put("/{staff_id}/participants/{participant_id}", status_code=204)
def assign(staff_id: PathId, participant_id: PathId, actor: AdminActor, db: DB) -> Response:
    staff = _own_staff(db, actor, staff_id)
    person = db.get(Participant, participant_id)
    if person is None or person.centre_id != actor.centre_id:
        raise not_found("participant")
    if db.get(Assignment, (staff.id, person.id)) is None:
        db.add(Assignment(staff_id=staff.id, participant_id=person.id))
        db.commit()
    return Response(status_code=204)


@router.delete("/{staff_id}/participants/{participant_id}", status_code=204)
def unassign(staff_id: PathId, participant_id: PathId, actor: AdminActor, db: DB) -> Response:
    staff = _own_staff(db, actor, staff_id)
    row = db.get(Assignment, (staff.id, participant_id))
    if row is not None:
        db.delete(row)
        db.commit()
    return Response(status_code=204)
