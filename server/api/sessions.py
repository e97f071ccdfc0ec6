"""Game sessions: create one with its players (each gets a join code), read, end, results."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request, Response
from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from server.api.schemas import (
    DB_INT_MAX,
    BocciaResultsOut,
    PathId,
    PlayerOut,
    ResultOut,
    SessionCreated,
    SessionIn,
    SessionOut,
    SummaryOut,
    refusals,
)
from server.auth import DB, Actor, CurrentActor, not_found, readable_participant, visible_participant_ids
from server.db import results as results_db
from server.db import sessions as sessions_db
from server.db.models import GameSession, SessionPlayer, SessionSummary
from server.estimation.templates import list_templates
from server.games.engine import GameConfigError
from server.games.registry import ROOMS, make_room

router = APIRouter(prefix="/api/sessions", tags=["sessions"], responses=refusals(401, 404, 409))
MAX_PAGE = 100  # sessions per page of GET /api/sessions


def _bad_request(code: str, message: str) -> HTTPException:
    return HTTPException(422, detail={"code": code, "message": message})


def _out(request: Request, row: GameSession, readable: set[int] | None = None) -> dict:
    """The session as `actor` may see it: `readable` (None: all) limits the players shown."""
    base = str(request.base_url)
    ws_base = "ws" + base[len("http") :] if base.startswith("http") else base
    return dict(
        id=row.id,
        game=row.game,
        template=row.template,
        seed=row.seed,
        options=row.options,
        status=row.status,
        created_at=row.created_at,
        ended_at=row.ended_at,
        display_url=f"{ws_base}ws/display",
        players=[
            PlayerOut(
                slot=p.slot,
                participant_id=p.participant_id,
                display_name=p.participant.display_name,
                join_code=p.join_code,
                join_code_expires_at=p.join_code_expires_at,
                join_url=f"{base}join?code={p.join_code}",
            )
            for p in row.players
            if readable is None or p.participant_id in readable
        ],
    )


def _own_session(db: Session, actor: Actor, session_id: int) -> GameSession:
    """Admins see their centre's sessions; caregivers the ones they created."""
    row = sessions_db.load_session(db, session_id)
    if row is None or row.centre_id != actor.centre_id or (not actor.is_admin and row.created_by != actor.staff.id):
        raise not_found("session")
    return row


def _readable(db: Session, actor: Actor) -> set[int] | None:
    """The participants whose part of a session this actor may see, checked at every read: a
    caregiver's own session keeps only the players still assigned to them (None: all, for admins)."""
    return None if actor.is_admin else set(visible_participant_ids(db, actor))


@router.post("", response_model=SessionCreated, status_code=201)
def create(body: SessionIn, request: Request, actor: CurrentActor, db: DB) -> dict:
    games = request.app.state.hub.games
    if body.game not in games:
        raise _bad_request("unknown_game", f"Unknown game; choose one of {sorted(games)}.")
    if body.game == "exercise":
        if body.template is None:
            raise _bad_request("template_required", "Choose the exercise template to follow.")
        if body.template not in list_templates():
            raise _bad_request("unknown_template", "There is no exercise template of that name.")
    if body.game in ROOMS:
        try:
            make_room(body.game, 0, 0, body.options)
        except (GameConfigError, TypeError, ValueError) as exc:
            code = exc.code if isinstance(exc, GameConfigError) else "game.error.bad_option"
            raise _bad_request(code, f"These game settings cannot be used: {exc}") from None
    elif body.options:
        raise _bad_request("options_not_supported", "This game has no settings.")
    if len(set(body.participants)) != len(body.participants):
        raise _bad_request("duplicate_participant", "A participant can only play once.")
    people = [readable_participant(db, actor, pid) for pid in body.participants]
    settings = request.app.state.settings
    row, token = sessions_db.create_session(
        db,
        centre_id=actor.centre_id,
        created_by=actor.staff.id,
        game=body.game,
        template=body.template,
        seed=settings.seed if body.seed is None else body.seed,
        options=body.options,
        participants=people,
        code_ttl_s=settings.join_code_ttl_s,
    )
    loaded = sessions_db.load_session(db, row.id)
    if loaded is None:  # deleted between the commit and this read
        raise not_found("session")
    return {**_out(request, loaded), "display_token": token}


@router.get("", response_model=list[SessionOut])
def list_sessions(
    request: Request,
    response: Response,
    actor: CurrentActor,
    db: DB,
    offset: Annotated[int, Query(ge=0, le=DB_INT_MAX)] = 0,
    limit: Annotated[int, Query(ge=1, le=MAX_PAGE)] = 50,
) -> list[dict]:
    """One page of the sessions one may see, newest first (two queries whatever the page size).
    `X-Total-Count` has the number of all of them; `Link: <...>; rel="next"` the next page's URL."""
    visible = GameSession.centre_id == actor.centre_id
    if not actor.is_admin:
        visible = visible & (GameSession.created_by == actor.staff.id)
    total = db.scalar(select(func.count(GameSession.id)).where(visible)) or 0
    rows = db.scalars(
        select(GameSession)
        .where(visible)
        .options(selectinload(GameSession.players).selectinload(SessionPlayer.participant))
        .order_by(GameSession.id.desc())
        .offset(offset)
        .limit(limit)
    )
    response.headers["X-Total-Count"] = str(total)
    if offset + limit < total:
        following = request.url.include_query_params(offset=offset + limit, limit=limit)
        response.headers["Link"] = f'<{following}>; rel="next"'
    readable = _readable(db, actor)
    return [_out(request, row, readable) for row in rows]


@router.get("/{session_id}", response_model=SessionOut)
def get(session_id: PathId, request: Request, actor: CurrentActor, db: DB) -> dict:
    return _out(request, _own_session(db, actor, session_id), _readable(db, actor))


@router.post("/{session_id}/players/{slot}/code", response_model=SessionOut)
def renew_code(session_id: PathId, slot: PathId, request: Request, actor: CurrentActor, db: DB) -> dict:
    """A fresh join code for one player (the old one stops working)."""
    row = _own_session(db, actor, session_id)
    readable = _readable(db, actor)
    player = next((p for p in row.players if p.slot == slot), None)
    if player is None or (readable is not None and player.participant_id not in readable):
        raise not_found("player")
    sessions_db.renew_join_code(db, player, request.app.state.settings.join_code_ttl_s)
    loaded = sessions_db.load_session(db, session_id)
    if loaded is None:  # deleted meanwhile
        raise not_found("session")
    return _out(request, loaded, readable)


def _pause(session_id: int, request: Request, actor: Actor, db: Session, paused: bool) -> dict:
    _own_session(db, actor, session_id)
    outcome = request.app.state.hub.pause(session_id, paused)
    if outcome == "not_live":
        raise HTTPException(
            409, detail={"code": "session_not_live", "message": "No phone or display is connected to this session yet."}
        )
    if outcome == "not_pausable":
        raise HTTPException(409, detail={"code": "not_pausable", "message": "This session's game cannot be paused."})
    return _out(request, _own_session(db, actor, session_id), _readable(db, actor))


# async: the hub's rooms live on the event loop, so they are only touched from its thread.
@router.post("/{session_id}/pause", response_model=SessionOut)
async def pause(session_id: PathId, request: Request, actor: CurrentActor, db: DB) -> dict:
    """Staff pause a live game (players keep their places; the round waits)."""
    return _pause(session_id, request, actor, db, True)


@router.post("/{session_id}/resume", response_model=SessionOut)
async def resume(session_id: PathId, request: Request, actor: CurrentActor, db: DB) -> dict:
    """Staff resume a paused game (after a short countdown)."""
    return _pause(session_id, request, actor, db, False)


@router.post("/{session_id}/end", response_model=SessionOut)
async def end(session_id: PathId, request: Request, actor: CurrentActor, db: DB) -> dict:
    _own_session(db, actor, session_id)
    if not await request.app.state.hub.end(session_id):
        sessions_db.mark_ended(db, session_id)
        if db.get(SessionSummary, session_id) is None:
            results_db.write_summary(db, session_id, 0, 0.0)
    db.expire_all()
    return _out(request, _own_session(db, actor, session_id), _readable(db, actor))


@router.get("/{session_id}/results", response_model=list[ResultOut])
def session_results(session_id: PathId, actor: CurrentActor, db: DB) -> list:
    row = _own_session(db, actor, session_id)
    readable = _readable(db, actor)
    return [r for r in results_db.results_for_session(db, row.id) if readable is None or r.participant_id in readable]


@router.get("/{session_id}/boccia", response_model=BocciaResultsOut)
def session_boccia(session_id: PathId, actor: CurrentActor, db: DB) -> dict:
    """A boccia session's throws (distance to the jack) and ends (points, winner); empty for other games."""
    row = _own_session(db, actor, session_id)
    throws, ends = results_db.boccia_for_session(db, row.id)
    readable = _readable(db, actor)
    return {"throws": [t for t in throws if readable is None or t.participant_id in readable], "ends": ends}


@router.get("/{session_id}/summary", response_model=SummaryOut)
def summary(session_id: PathId, actor: CurrentActor, db: DB) -> SessionSummary | SummaryOut:
    row = _own_session(db, actor, session_id)
    found = db.get(SessionSummary, row.id)
    if found is None:
        raise not_found("summary")
    readable = _readable(db, actor)
    if readable is None or {p.participant_id for p in row.players} <= readable:
        return found
    # a caregiver no longer assigned to every player: the figures of the players still theirs only
    mine = [r.dtw_score for r in results_db.results_for_session(db, row.id) if r.participant_id in readable]
    return SummaryOut(
        session_id=row.id,
        players=sum(p.participant_id in readable for p in row.players),
        exercises=len(mine),
        mean_dtw=sum(mine) / len(mine) if mine else None,
        duration_s=found.duration_s,
        created_at=found.created_at,
    )
