"""Game sessions in the database: creation with per-player join codes, look-ups for sockets."""

from __future__ import annotations

import hmac
import secrets
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload

from server.db.engine import aware
from server.db.models import GameSession, Participant, SessionPlayer, token_digest, utcnow

JOIN_CODE_DIGITS = 6


def _new_join_code(db: Session, now: datetime) -> str:
    """Six random digits not held by any unexpired player slot."""
    while True:
        code = f"{secrets.randbelow(10**JOIN_CODE_DIGITS):0{JOIN_CODE_DIGITS}d}"
        clash = db.scalar(
            select(SessionPlayer.id).where(SessionPlayer.join_code == code, SessionPlayer.join_code_expires_at > now)
        )
        if clash is None:
            return code


def create_session(
    db: Session,
    *,
    centre_id: int,
    created_by: int,
    game: str,
    template: str | None,
    seed: int,
    participants: list[Participant],
    code_ttl_s: float,
    options: dict | None = None,
) -> tuple[GameSession, str]:
    """Create a session; returns it and its display token (only its hash is stored)."""
    token = secrets.token_urlsafe(24)
    now = utcnow()
    row = GameSession(
        centre_id=centre_id,
        created_by=created_by,
        game=game,
        template=template,
        seed=seed,
        options=options or None,
        display_token_hash=token_digest(token),
    )
    db.add(row)
    for slot, person in enumerate(participants):
        code = _new_join_code(db, now)
        row.players.append(
            SessionPlayer(
                slot=slot,
                participant_id=person.id,
                join_code=code,
                join_code_expires_at=now + timedelta(seconds=code_ttl_s),
            )
        )
        db.flush()
    db.commit()
    return row, token


def renew_join_code(db: Session, player: SessionPlayer, code_ttl_s: float) -> SessionPlayer:
    now = utcnow()
    player.join_code = _new_join_code(db, now)
    player.join_code_expires_at = now + timedelta(seconds=code_ttl_s)
    db.commit()
    return player


@dataclass(frozen=True)
class SlotGrant:
    """What a valid join code lets a phone into: one player slot of one open session."""

    session_id: int
    slot: int
    participant_id: int
    participant_name: str
    consent: bool


def find_join_code(db: Session, code: str) -> tuple[SlotGrant | None, str | None]:
    """(grant, None) for a valid code, else (None, reason) with reason "unknown" | "expired" |
    "ended". Codes are reused after expiry, so the newest slot holding the code decides."""
    player = db.scalar(
        select(SessionPlayer)
        .where(SessionPlayer.join_code == code)
        .order_by(SessionPlayer.join_code_expires_at.desc())
        .options(selectinload(SessionPlayer.session), selectinload(SessionPlayer.participant))
    )
    if player is None:
        return None, "unknown"
    if aware(player.join_code_expires_at) <= utcnow():
        return None, "expired"
    if player.session.status == "ended":
        return None, "ended"
    return SlotGrant(
        player.session_id,
        player.slot,
        player.participant_id,
        player.participant.display_name,
        player.participant.consent,
    ), None


def display_token_valid(db: Session, session_id: int, token: str, paired: bool = False) -> bool:
    """The session is open and the token is its display token (or `paired`: the token is the key of
    a display staff attached to it, server/realtime/pairing.py)."""
    row = db.get(GameSession, session_id)
    return (
        row is not None
        and row.status != "ended"
        and (paired or hmac.compare_digest(row.display_token_hash, token_digest(token)))
    )


def renew_display_token(db: Session, row: GameSession) -> str:
    """A new display token (only its hash is stored, so the old one cannot be shown again)."""
    token = secrets.token_urlsafe(24)
    row.display_token_hash = token_digest(token)
    db.commit()
    return token


def join_codes(db: Session, session_id: int) -> list[str]:
    """The current join code of every player slot of a session, in slot order."""
    return list(db.scalars(select(SessionPlayer.join_code).where(SessionPlayer.session_id == session_id)
                           .order_by(SessionPlayer.slot)))  # fmt: skip


def player_names(db: Session, session_id: int) -> list[str]:
    """Every player slot's participant name, in slot order (the lobby shows names, not "Player 1")."""
    return list(
        db.scalars(
            select(Participant.display_name)
            .join(SessionPlayer)
            .where(SessionPlayer.session_id == session_id)
            .order_by(SessionPlayer.slot)
        )
    )


def load_session(db: Session, session_id: int) -> GameSession | None:
    return db.scalar(
        select(GameSession)
        .where(GameSession.id == session_id)
        .options(selectinload(GameSession.players).selectinload(SessionPlayer.participant))
    )


def mark_ended(db: Session, session_id: int) -> None:
    row = db.get(GameSession, session_id)
    if row is not None and row.status != "ended":
        row.status = "ended"
        row.ended_at = utcnow()
        db.commit()
