"""Depth watchers' tokens and the visitor counts per centre per day (migration 0006)."""

from __future__ import annotations

import secrets
from datetime import date
from typing import cast

from sqlalchemy import CursorResult, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server.db.models import DepthWatcher, VisitorDay, token_digest, utcnow


def add_watcher(db: Session, centre_id: int, name: str) -> tuple[DepthWatcher, str]:
    """A new watcher and its token (shown once; only its SHA-256 is kept, like staff tokens)."""
    token = secrets.token_urlsafe(32)
    row = DepthWatcher(centre_id=centre_id, name=name, token_hash=token_digest(token))
    db.add(row)
    db.commit()
    return row, token


def watcher_of(db: Session, token: str) -> DepthWatcher | None:
    return db.scalar(select(DepthWatcher).where(DepthWatcher.token_hash == token_digest(token)))


def count(db: Session, watcher: DepthWatcher, day: date, visitors: int, interested: int) -> None:
    """Add to the day's counts of the watcher's centre (the row is made on the day's first report)."""
    watcher.last_report_at = utcnow()
    if visitors or interested:
        for _ in range(2):  # two watchers making the day's row at once: the second adds to it
            changed = cast(
                CursorResult,
                db.execute(
                    update(VisitorDay)
                    .where(VisitorDay.centre_id == watcher.centre_id, VisitorDay.day == day)
                    .values(visitors=VisitorDay.visitors + visitors, interested=VisitorDay.interested + interested)
                ),
            )
            if changed.rowcount:
                break
            try:
                with db.begin_nested():
                    db.add(VisitorDay(centre_id=watcher.centre_id, day=day, visitors=visitors, interested=interested))
                break
            except IntegrityError:
                continue
    db.commit()


def days(db: Session, centre_id: int, since: date) -> list[VisitorDay]:
    return list(
        db.scalars(
            select(VisitorDay)
            .where(VisitorDay.centre_id == centre_id, VisitorDay.day >= since)
            .order_by(VisitorDay.day.desc())
        )
    )


def watchers(db: Session, centre_id: int) -> list[DepthWatcher]:
    return list(db.scalars(select(DepthWatcher).where(DepthWatcher.centre_id == centre_id).order_by(DepthWatcher.id)))
