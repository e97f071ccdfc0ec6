"""`/dashboard/visitors`: how many people came to the play area per day and how many lingered
(counted by `taiso depth watch`, docs/depth.md; counts only), and, for admins, the centre's depth
cameras and a form that issues a new one's token (shown once)."""

from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response

from server.dashboard.api_client import ApiError
from server.dashboard.context import PREFIX, Page, page
from server.dashboard.device_pages import server_base

router = APIRouter(prefix=PREFIX, include_in_schema=False)


async def _visitors_page(p: Page, status: int = 200, **values: object) -> Response:
    days = await p.api.get("/api/visitors", params={"days": 30})
    watchers = await p.api.get("/api/depth-watchers") if p.is_admin else None
    return p.render(
        "visitors.html",
        status=status,
        days=days,
        watchers=watchers,
        total=sum(d["visitors"] for d in days),
        server=server_base(p),
        **values,
    )


@router.get("/visitors")
@page
async def visitors(p: Page) -> Response:
    return await _visitors_page(p)


@router.post("/visitors/watchers")
@page
async def add_watcher(p: Page) -> Response:
    name = str((await p.request.form()).get("name", "")).strip()
    try:
        added = await p.api.post("/api/depth-watchers", json={"name": name})
    except ApiError as exc:
        if exc.status != 422:
            raise
        return await _visitors_page(p, 422, error="visitors.error.name")
    return await _visitors_page(p, 201, new_token=added["token"], new_name=added["name"])


@router.post("/visitors/watchers/{watcher_id}/remove")
@page
async def remove_watcher(p: Page, watcher_id: int) -> Response:
    await p.api.call("DELETE", f"/api/depth-watchers/{watcher_id}")
    return RedirectResponse(f"{PREFIX}/visitors", status_code=303)
