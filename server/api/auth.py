"""Log-in (OAuth2 password flow, as FastAPI's security docs suggest), log-out, and "who am I".

Refused sign-ins are rate limited per address and per user name (server/api/sign_in_limit.py);
a limited try gets 429 with Retry-After and its password is not even checked.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, Response, status
from fastapi.security import OAuth2PasswordRequestForm
from sqlalchemy import delete

from server.api.schemas import CentreOut, StaffOut, TokenOut
from server.api.sign_in_limit import SignInLimit
from server.auth import DB, CurrentActor, authenticate, issue_token, oauth2_scheme
from server.db.models import AuthToken, Centre, token_digest

router = APIRouter(prefix="/api", tags=["auth"])


def sign_in_limit(request: Request) -> SignInLimit:
    """The app's one limiter (created on first use, so every app and test server has its own)."""
    if not hasattr(request.app.state, "sign_in_limit"):
        request.app.state.sign_in_limit = SignInLimit()
    return request.app.state.sign_in_limit


@router.post(
    "/auth/token",
    response_model=TokenOut,
    responses={
        401: {"description": "wrong user name or password"},
        429: {"description": "too many refused sign-ins; see Retry-After"},
    },
)
def login(request: Request, form: Annotated[OAuth2PasswordRequestForm, Depends()], db: DB) -> TokenOut:
    limit = sign_in_limit(request)
    address = request.client.host if request.client else "unknown"
    wait = limit.reserve(address, form.username)  # counted as refused until the password is right
    if wait is not None:
        raise HTTPException(
            status.HTTP_429_TOO_MANY_REQUESTS,
            detail={"code": "too_many_sign_ins", "message": f"Too many refused sign-ins; try again in {wait} s."},
            headers={"Retry-After": str(wait)},
        )
    staff = authenticate(db, form.username, form.password)
    if staff is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail={"code": "login_failed", "message": "The user name or password is not right."},
            headers={"WWW-Authenticate": "Bearer"},
        )
    ttl = request.app.state.settings.token_ttl_s
    token = issue_token(db, staff, ttl)
    limit.succeeded(address, form.username)
    return TokenOut(access_token=token, expires_in=int(ttl))


@router.delete("/auth/token", status_code=204)
def logout(actor: CurrentActor, token: Annotated[str | None, Depends(oauth2_scheme)], db: DB) -> Response:
    """Sign out: the bearer token of this request stops working at once (401 afterwards)."""
    db.execute(delete(AuthToken).where(AuthToken.token_hash == token_digest(token or "")))
    db.commit()
    return Response(status_code=204)


@router.get("/me", response_model=StaffOut)
def me(actor: CurrentActor) -> StaffOut:
    return StaffOut.model_validate(actor.staff)


@router.get("/centre", response_model=CentreOut)
def centre(actor: CurrentActor, db: DB) -> CentreOut:
    return CentreOut.model_validate(db.get(Centre, actor.centre_id))
