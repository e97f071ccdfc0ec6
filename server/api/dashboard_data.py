"""Read models the dashboard needs beyond the resource routers: the games a session can run and
the settings each takes, and the sessions one participant played in (paged in SQL, with their
scores), for whoever may read that participant — a caregiver may not read a session staff ran,
but may read that their participant played in it, and which game it was."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from pydantic import BaseModel
from sqlalchemy import func, select

from server.api.schemas import DB_INT_MAX, PathId, UtcDatetime, movement_match, refusals
from server.auth import DB, CurrentActor, readable_participant
from server.db.models import ExerciseResult, GameSession, SessionPlayer
from server.games.registry import ROOMS
from server.games.rhythm import MAX_BPM, MIN_BPM

router = APIRouter(prefix="/api", tags=["dashboard data"], responses=refusals(401, 404))


class ParticipantSession(BaseModel):
    id: int
    game: str
    template: str | None
    status: str
    created_at: UtcDatetime
    ended_at: UtcDatetime | None
    exercises: int
    mean_dtw: float | None
    best_dtw: float | None
    mean_match: float | None = None  # movement match 0-100 (docs/templates.md)
    best_match: float | None = None
    last_result_at: UtcDatetime | None


class ParticipantSessionPage(BaseModel):
    total: int
    offset: int
    limit: int
    sessions: list[ParticipantSession]


class GameOption(BaseModel):
    name: str
    default: int | float  # counts stay integers in the JSON
    minimum: int | float
    maximum: int | float
    integer: bool


# The settings staff may choose when creating a session, with the ranges the games' `validate`
# accepts (tests/integration/test_dashboard_data_api.py holds the two together).
_RANGES = {
    "tempo_bpm": (MIN_BPM, MAX_BPM),
    "gates": (1, 200),
    "moles": (1, 100),
    "rounds": (1, 20),
    "ends": (1, 12),
    "balls_per_side": (1, 6),
}
_OFFERED = {
    "rhythm": ("tempo_bpm", "gates", "rounds"),
    "whack_a_mole": ("tempo_bpm", "moles", "rounds"),
    "boccia": ("ends", "balls_per_side"),
}


@router.get("/games", response_model=list[str])
def games(request: Request, actor: CurrentActor) -> list[str]:
    """The games `POST /api/sessions` accepts."""
    return sorted(request.app.state.hub.games)


@router.get("/game-options", response_model=dict[str, list[GameOption]])
def game_options(actor: CurrentActor) -> dict[str, list[GameOption]]:
    """Per game, the `options` of `POST /api/sessions` offered to staff: default and allowed range."""
    out = {}
    for game, names in _OFFERED.items():
        defaults = ROOMS[game][1]()
        out[game] = [
            GameOption(
                name=n,
                default=getattr(defaults, n),
                minimum=_RANGES[n][0],
                maximum=_RANGES[n][1],
                integer=isinstance(getattr(defaults, n), int),
            )
            for n in names
        ]
    return out


@router.get("/participants/{participant_id}/sessions", response_model=ParticipantSessionPage)
def participant_sessions(
    participant_id: PathId,
    actor: CurrentActor,
    db: DB,
    offset: Annotated[int, Query(ge=0, le=DB_INT_MAX)] = 0,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
) -> ParticipantSessionPage:
    """The sessions this participant played, newest first, with their own results' scores."""
    person = readable_participant(db, actor, participant_id)
    played = select(SessionPlayer.session_id).where(SessionPlayer.participant_id == person.id)
    total = db.scalar(select(func.count()).select_from(played.subquery())) or 0
    scores = (
        select(
            ExerciseResult.session_id,
            func.count(ExerciseResult.id).label("n"),
            func.avg(ExerciseResult.dtw_score).label("mean"),
            func.min(ExerciseResult.dtw_score).label("best"),
            func.avg(ExerciseResult.quality).label("mean_q"),
            func.max(ExerciseResult.quality).label("best_q"),
            func.max(ExerciseResult.ended_at).label("last"),
        )
        .where(ExerciseResult.participant_id == person.id)
        .group_by(ExerciseResult.session_id)
        .subquery()
    )
    rows = db.execute(
        select(GameSession, scores.c.n, scores.c.mean, scores.c.best, scores.c.mean_q, scores.c.best_q, scores.c.last)
        .outerjoin(scores, scores.c.session_id == GameSession.id)
        .where(GameSession.id.in_(played))
        .order_by(GameSession.created_at.desc(), GameSession.id.desc())
        .offset(offset)
        .limit(limit)
    ).all()
    return ParticipantSessionPage(
        total=total,
        offset=offset,
        limit=limit,
        sessions=[
            ParticipantSession(
                id=s.id,
                game=s.game,
                template=s.template,
                status=s.status,
                created_at=s.created_at,
                ended_at=s.ended_at,
                exercises=n or 0,
                mean_dtw=mean,
                best_dtw=best,
                mean_match=movement_match(mean_q),
                best_match=movement_match(best_q),
                last_result_at=last,
            )
            for s, n, mean, best, mean_q, best_q, last in rows
        ],
    )
