"""Helpers of the dashboard tests: a browser-like HTTP client signed in through the dashboard's
form (cookie kept), and bulk rows for the "thousands of sessions" case."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import httpx
from sqlalchemy import select

from integration.serverkit import PASSWORD, Deployment
from server.db.engine import make_engine, session_factory
from server.db.models import ExerciseResult, GameSession, SessionPlayer, Staff


def dashboard(base: str, username: str | None = None, password: str = PASSWORD, lang: str = "en") -> httpx.Client:
    """A client that signed in at /dashboard/sign-in (no redirects followed: tests check them)."""
    client = httpx.Client(base_url=base, timeout=60, headers={"Accept-Language": lang})
    if username is not None:
        r = client.post("/dashboard/sign-in", data={"username": username, "password": password})
        assert r.status_code == 303, r.text
        assert "taiso_dashboard" in client.cookies
    return client


def staff_id(dep: Deployment, username: str) -> int:
    with session_factory(make_engine(dep.database_url))() as db:
        return db.scalar(select(Staff.id).where(Staff.username == username))


def bulk_sessions(dep: Deployment, participant_id: int, count: int) -> None:
    """`count` ended one-player sessions with one result each, one a day back from today, written
    straight to the database in one transaction (replaying thousands of streams would take an hour;
    the trend test replays real streams)."""
    ada = staff_id(dep, "ada")
    now = datetime.now(UTC)
    with session_factory(make_engine(dep.database_url))() as db:
        centre = db.get(Staff, ada).centre_id
        for i in range(count):
            when = now - timedelta(days=i, hours=1)
            row = GameSession(
                centre_id=centre,
                created_by=ada,
                game="exercise",
                template="pose1",
                seed=0,
                status="ended",
                display_token_hash="0" * 64,
                created_at=when,
                ended_at=when,
            )
            row.players.append(
                SessionPlayer(
                    slot=0, participant_id=participant_id, join_code=f"{i % 10**6:06d}", join_code_expires_at=when
                )
            )
            db.add(row)
            db.flush()
            db.add(
                ExerciseResult(
                    session_id=row.id,
                    participant_id=participant_id,
                    template="pose1",
                    dtw_score=10.0 + (i % 7),
                    pose_accuracy=0.8,
                    duration_s=4.0,
                    frames=120,
                    quality=0.5 + 0.05 * (i % 7),  # the movement match / 100 (charted)
                    started_at=when - timedelta(seconds=4),
                    ended_at=when,
                )
            )
        db.commit()
