"""Depth watchers (`taiso depth watch`) and the visitor counts they make (docs/depth.md, "Watching
the play area").

An admin issues a watcher token (`POST /api/depth-watchers`, shown once, kept as its SHA-256). The
watcher sends `POST /api/depth-watchers/report` with it: how many people it sees and how many are
interested now, and what happened since its last report (a person arrived, became interested,
left). No image and nothing about who the people are: the server adds the arrivals and the
interested to the day's counts of the centre and keeps "someone interested now" in memory for the
big screens' attract mode (server/realtime/visitors.py).
"""

from __future__ import annotations

from datetime import date, datetime, timedelta
from typing import Annotated, Any, Literal
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response, status
from pydantic import BaseModel, Field, model_validator
from sqlalchemy.orm import Session

from server.api.schemas import DB_INT_MAX, Name, PathId, UtcDatetime, _In, _Out, record_schema, refusals
from server.auth import DB, AdminActor, CurrentActor, get_db, not_found, oauth2_scheme
from server.db import visitors as visitors_db
from server.db.models import DepthWatcher
from server.protocol.records import VisitorCount

router = APIRouter(prefix="/api", tags=["visitors"], responses=refusals(401, 403, 404))

MAX_PEOPLE = 100  # more people than a depth camera's field of view holds is a broken watcher
MAX_EVENTS = 500
MAX_DAYS = 366


class WatcherIn(_In):
    name: Annotated[Name, Field(max_length=100)]


class WatcherOut(_Out):
    id: int
    name: str
    created_at: UtcDatetime
    last_report_at: UtcDatetime | None


class NewWatcherOut(WatcherOut):
    token: str = Field(description="the watcher's token, shown only now: `taiso depth watch --token`")


class WatcherEvent(_In):
    event: Literal["arrived", "interested", "left"]
    person: Annotated[int, Field(ge=0, le=DB_INT_MAX, description="the watcher's own number for the person")]


class ReportIn(_In):
    in_view: Annotated[int, Field(ge=0, le=MAX_PEOPLE, description="people the camera sees now")]
    interested: Annotated[int, Field(ge=0, le=MAX_PEOPLE, description="of them, lingering long enough")]
    events: Annotated[list[WatcherEvent], Field(max_length=MAX_EVENTS)] = []

    @model_validator(mode="after")
    def _consistent(self) -> ReportIn:
        if self.interested > self.in_view:
            raise ValueError("interested cannot be more than in_view")
        return self


class ReportOut(BaseModel):
    day: date
    visitors: int = Field(description="arrivals this report added to the day")
    interested: int = Field(description="people this report counted as interested")


_VisitorFields: Any = record_schema(VisitorCount, row_id=False)


class VisitorDayOut(_VisitorFields):
    """A day's counts (`protocol.records.VisitorCount`)."""


def reporting_watcher(
    token: Annotated[str | None, Depends(oauth2_scheme)], db: Annotated[Session, Depends(get_db)]
) -> DepthWatcher:
    row = visitors_db.watcher_of(db, token) if token else None
    if row is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            headers={"WWW-Authenticate": "Bearer"},
            detail={
                "code": "token_invalid",
                "message": "This depth camera's token is not valid: an admin issues one on the dashboard's "
                "Visitors page.",
            },
        )
    return row


def centre_today(zone: str) -> date:
    try:
        tz = ZoneInfo(zone) if zone else None
    except (ZoneInfoNotFoundError, ValueError):
        tz = None
    return datetime.now(tz).date()


@router.post("/depth-watchers", response_model=NewWatcherOut, status_code=201)
def add_watcher(body: WatcherIn, actor: AdminActor, db: DB) -> dict:
    """A new depth watcher of the centre, with its token (shown once)."""
    row, token = visitors_db.add_watcher(db, actor.centre_id, body.name)
    return {**WatcherOut.model_validate(row).model_dump(), "token": token}


@router.get("/depth-watchers", response_model=list[WatcherOut])
def list_watchers(actor: AdminActor, db: DB) -> list:
    return visitors_db.watchers(db, actor.centre_id)


@router.delete("/depth-watchers/{watcher_id}", status_code=204)
def remove_watcher(watcher_id: PathId, request: Request, actor: AdminActor, db: DB) -> Response:
    """The watcher's token stops working; the counts it made stay."""
    row = db.get(DepthWatcher, watcher_id)
    if row is None or row.centre_id != actor.centre_id:
        raise not_found("watcher")
    db.delete(row)
    db.commit()
    request.app.state.visitors.forget(watcher_id)
    return Response(status_code=204)


@router.post("/depth-watchers/report", response_model=ReportOut, responses=refusals(422))
def report(
    body: ReportIn, request: Request, watcher: Annotated[DepthWatcher, Depends(reporting_watcher)], db: DB
) -> dict:
    """A watcher's report (no sign-in: its token). Counts only; nothing about who the people are."""
    arrived = sum(e.event == "arrived" for e in body.events)
    interested = sum(e.event == "interested" for e in body.events)
    today = centre_today(request.app.state.settings.time_zone)
    visitors_db.count(db, watcher, today, arrived, interested)
    request.app.state.visitors.report(watcher.id, watcher.centre_id, body.interested)
    return {"day": today, "visitors": arrived, "interested": interested}


@router.get("/visitors", response_model=list[VisitorDayOut])
def visitor_days(
    request: Request, actor: CurrentActor, db: DB, days: Annotated[int, Query(ge=1, le=MAX_DAYS)] = 30
) -> list:
    """People who came to the play area per day (and how many lingered), newest first; days
    without anyone are left out."""
    since = centre_today(request.app.state.settings.time_zone) - timedelta(days=days - 1)
    return visitors_db.days(db, actor.centre_id, since)
