"""Log-in (OAuth2 password flow, as FastAPI's security docs suggest) and "who am I"."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, status
from fastapi.security import OAuth2PasswordRequestForm

from server.api.schemas import CentreOut, StaffOut, TokenOut
from server.auth import DB, CurrentActor, authenticate, issue_token
from server.db.models import Centre

router = APIRouter(prefix="/api", tags=["auth"])


@router.post("/auth/token", response_model=TokenOut)
def login(request: Request, form: Annotated[OAuth2PasswordRequestForm, Depends()],
          db: DB) -> TokenOut:
    staff = authenticate(db, form.username, form.password)
    if staff is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                            detail={"code": "login_failed",
                                    "message": "The user name or password is not right."},
                            headers={"WWW-Authenticate": "Bearer"})
    ttl = request.app.state.settings.token_ttl_s
    return TokenOut(access_token=issue_token(db, staff, ttl), expires_in=int(ttl))


@router.get("/me", response_model=StaffOut)
def me(actor: CurrentActor) -> StaffOut:
    return StaffOut.model_validate(actor.staff)


@router.get("/centre", response_model=CentreOut)
def centre(actor: CurrentActor, db: DB) -> CentreOut:
    return CentreOut.model_validate(db.get(Centre, actor.centre_id))
