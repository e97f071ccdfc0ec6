"""The caregiver and staff dashboard at /dashboard: server-rendered pages (Jinja2, SVG charts) that
read everything through the REST API with the signed-in person's token (docs/dashboard.md)."""

from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse

from server.dashboard import device_pages, manage_pages, participant_pages, session_pages, sign_in, visitor_pages

STATIC = Path(__file__).parent / "static"
MEDIA_TYPES = {".css": "text/css", ".js": "text/javascript"}

router = APIRouter()
for module in (sign_in, participant_pages, session_pages, manage_pages, device_pages, visitor_pages):
    router.include_router(module.router)


@router.get("/dashboard/static/{name}", include_in_schema=False)
def static(name: str) -> FileResponse:
    path = STATIC / name
    if "/" in name or path.suffix not in MEDIA_TYPES or not path.is_file():
        raise HTTPException(404, detail={"code": "not_found", "message": "No such file."})
    return FileResponse(path, media_type=MEDIA_TYPES[path.suffix], headers={"Cache-Control": "no-cache"})


__all__ = ["router"]
