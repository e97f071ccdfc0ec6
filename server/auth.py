"""Staff authentication (argon2 password hashes, opaque bearer tokens) and the access rules.

Rules: admins manage their own centre; caregivers read only the participants assigned to them;
nobody sees another centre's rows (they get 404, as if the row did not exist).
"""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import timedelta
from functools import cache
from typing import Annotated

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from fastapi import Depends, HTTPException, Request, status
from fastapi.security import OAuth2PasswordBearer
from sqlalchemy import select
from sqlalchemy.orm import Session

from server.db.engine import aware
from server.db.models import Assignment, AuthToken, Participant, Staff, token_digest, utcnow

ROLES = ("admin", "caregiver")
_hasher = PasswordHasher()
# auto_error off: a missing token gets the same documented refusal as a wrong one (token_invalid).
oauth2_scheme = OAuth2PasswordBearer(tokenUrl="/api/auth/token", auto_error=False)


def hash_password(password: str) -> str:
    return _hasher.hash(password)


def verify_password(password_hash: str, password: str) -> bool:
    try:
        return _hasher.verify(password_hash, password)
    except (VerificationError, InvalidHashError):
        return False


def issue_token(db: Session, staff: Staff, ttl_s: float) -> str:
    token = secrets.token_urlsafe(32)
    db.add(AuthToken(staff_id=staff.id, token_hash=token_digest(token), expires_at=utcnow() + timedelta(seconds=ttl_s)))
    db.commit()
    return token


# User names are unique per centre only (so that no centre learns another's names), so a name may
# belong to a few accounts; the password says which. Every sign-in checks this many hashes at
# least, so the time it takes does not tell whether the name exists in none, one or two centres.
SAME_COST_CHECKS = 2


@cache
def _dummy_hash() -> str:
    return _hasher.hash(secrets.token_urlsafe(16))


def authenticate(db: Session, username: str, password: str) -> Staff | None:
    """The account with this name whose password this is (the oldest, should two centres' share both)."""
    # A NUL is in no account's name (names are letters, digits and _.@-) and PostgreSQL's text
    # cannot even compare one: such a name finds nobody, at the same cost as a wrong password.
    query = select(Staff).where(Staff.username == username).order_by(Staff.id)
    candidates = [] if "\x00" in username else list(db.scalars(query))
    found = None
    for staff in candidates:
        if verify_password(staff.password_hash, password) and found is None:
            found = staff
    for _ in range(len(candidates), SAME_COST_CHECKS):
        verify_password(_dummy_hash(), password)
    return found


def get_db(request: Request) -> Iterator[Session]:
    with request.app.state.sessions() as db:
        yield db


@dataclass(frozen=True)
class Actor:
    """The logged-in staff member a request acts for."""

    staff: Staff

    @property
    def centre_id(self) -> int:
        return self.staff.centre_id

    @property
    def is_admin(self) -> bool:
        return self.staff.role == "admin"


def current_actor(token: Annotated[str | None, Depends(oauth2_scheme)], db: DB) -> Actor:
    row = db.scalar(select(AuthToken).where(AuthToken.token_hash == token_digest(token))) if token else None
    if row is None or aware(row.expires_at) < utcnow():
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail={"code": "token_invalid", "message": "Please log in again."},
            headers={"WWW-Authenticate": "Bearer"},
        )
    staff = db.get(Staff, row.staff_id)
    assert staff is not None  # cascade deletes tokens with their staff
    return Actor(staff)


def require_admin(actor: CurrentActor) -> Actor:
    if not actor.is_admin:
        raise forbidden()
    return actor


def forbidden() -> HTTPException:
    return HTTPException(
        status.HTTP_403_FORBIDDEN, detail={"code": "forbidden", "message": "Your account may not do this."}
    )


def not_found(what: str) -> HTTPException:
    return HTTPException(
        status.HTTP_404_NOT_FOUND, detail={"code": f"{what}_not_found", "message": f"No such {what} in your centre."}
    )


def readable_participant(db: Session, actor: Actor, participant_id: int) -> Participant:
    """The participant if this actor may read them, else 404 (no hint that they exist)."""
    person = db.get(Participant, participant_id)
    if person is None or person.centre_id != actor.centre_id:
        raise not_found("participant")
    if not actor.is_admin and db.get(Assignment, (actor.staff.id, person.id)) is None:
        raise not_found("participant")
    return person


def visible_participant_ids(db: Session, actor: Actor) -> list[int]:
    query = select(Participant.id).where(Participant.centre_id == actor.centre_id)
    if not actor.is_admin:
        query = query.join(Assignment, Assignment.participant_id == Participant.id).where(
            Assignment.staff_id == actor.staff.id
        )
    return list(db.scalars(query))


DB = Annotated[Session, Depends(get_db)]
CurrentActor = Annotated[Actor, Depends(current_actor)]
AdminActor = Annotated[Actor, Depends(require_admin)]
