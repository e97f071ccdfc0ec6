"""Exercise templates a session can follow (from server/estimation/templates)."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.schemas import refusals
from server.auth import CurrentActor
from server.realtime.estimation_link import exercise_templates

router = APIRouter(prefix="/api/templates", tags=["templates"], responses=refusals(401))


@router.get("", response_model=list[str])
def templates(actor: CurrentActor) -> list[str]:
    return sorted(exercise_templates())
