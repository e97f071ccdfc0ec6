"""Exercise templates a session can follow (from server/estimation/templates)."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.schemas import refusals
from server.auth import CurrentActor
from server.estimation.templates import list_templates

router = APIRouter(prefix="/api/templates", tags=["templates"], responses=refusals(401))


@router.get("", response_model=list[str])
def templates(actor: CurrentActor) -> list[str]:
    return sorted(list_templates())


MOTION_FPS = 15.0  # enough for the big screen's coach figure; a few kB per template


@router.get("/{name}/motion", responses=refusals(404))
def motion(name: str) -> dict:
    """A template's movement for the big screen's coach figure (docs/display.md): its titles and
    its arm angles (per frame both arms' θ1…θ4, radians) at MOTION_FPS. No sign-in: a display has
    none, and a template is no one's data."""
    from fastapi import HTTPException

    from server.estimation.templates import load_template

    try:
        tpl = load_template(name)
    except KeyError:
        raise HTTPException(
            404, {"code": "unknown_template", "message": "There is no template of that name."}
        ) from None
    step = max(1, round(tpl.fps / MOTION_FPS))
    frames = tpl.angles[::step]
    return {
        "name": tpl.name,
        "title": tpl.title,
        "fps": tpl.fps / step,
        "angles": [[[round(float(v), 4) for v in arm] for arm in frame] for frame in frames],
    }
