"""Participant records written and read by live sessions (the body calibration: a T-pose, or
limb lengths measured from the person's movement)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from server.db.models import Participant


def save_calibration(db: Session, participant_id: int, record: dict) -> None:
    person = db.get(Participant, participant_id)
    if person is not None:
        person.calibration = record
        db.commit()


def load_calibration(db: Session, participant_id: int) -> dict | None:
    person = db.get(Participant, participant_id)
    return None if person is None else person.calibration
