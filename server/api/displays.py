"""Big screens: kiosk displays pairing themselves (server/realtime/pairing.py), staff attaching or
moving one to a session, and a fresh display token for a session at any time."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Request
from pydantic import BaseModel, Field

from server.api.schemas import PathId, refusals
from server.api.sessions import _own_session
from server.auth import DB, CurrentActor
from server.db import sessions as sessions_db

router = APIRouter(prefix="/api", tags=["displays"], responses=refusals(401, 404, 409))


class PairIn(BaseModel):
    key: Annotated[str, Field(min_length=20, max_length=200, pattern=r"^[A-Za-z0-9_-]+$")]


class PairOut(BaseModel):
    code: str
    session: int | None = None
    attract: bool = Field(
        False,
        description="someone lingers in front of this screen (a depth watcher "
        "says so): an idle screen invites them to join",
    )


class AttachIn(BaseModel):
    code: Annotated[str, Field(pattern=r"^[0-9]{6}$")]


class DisplayOut(BaseModel):
    code: str
    session: int | None = None


@router.post("/displays/pair", response_model=PairOut)
def pair(body: PairIn, request: Request) -> dict:
    """A display asks (no sign-in: it has only its own key): its pairing code, and the session
    staff attached it to, if any."""
    entry = request.app.state.pairings.poll(body.key)
    return {
        "code": entry.code,
        "session": entry.session_id,
        "attract": request.app.state.visitors.attract(entry.centre_id),
    }


@router.get("/displays", response_model=list[DisplayOut])
def list_displays(request: Request, actor: CurrentActor) -> list[dict]:
    """The centre's attached displays and the session each shows."""
    return [{"code": e.code, "session": e.session_id} for e in request.app.state.pairings.of_centre(actor.centre_id)]


@router.post("/sessions/{session_id}/displays", response_model=DisplayOut)
def attach(session_id: PathId, body: AttachIn, request: Request, actor: CurrentActor, db: DB) -> dict:
    """Show this session on the display with this pairing code (attaching it, or moving it here)."""
    row = _own_session(db, actor, session_id)
    if row.status == "ended":
        raise HTTPException(409, {"code": "session_ended", "message": "This session has ended."})
    entry = request.app.state.pairings.attach(body.code, actor.centre_id, session_id)
    if entry is None:
        raise HTTPException(
            404,
            {
                "code": "pairing_code_unknown",
                "message": "No big screen shows this code. Check the number on the screen.",
            },
        )
    return {"code": entry.code, "session": entry.session_id}


@router.post("/sessions/{session_id}/display-token")
def renew_display_token(session_id: PathId, actor: CurrentActor, db: DB) -> dict:
    """A new display token for the session (the old one stops working for new connections)."""
    row = _own_session(db, actor, session_id)
    return {"display_token": sessions_db.renew_display_token(db, row)}
