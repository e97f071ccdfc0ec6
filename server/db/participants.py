"""Participant records written from live sessions (the body calibration of the T-pose)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from server.db.models import Participant


def save_calibration(db: Session, participant_id: int, record: dict) -> None:
    person = db.get(Participant, participant_id)
    if person is not None:
        person.calibration = record
        db.commit()
