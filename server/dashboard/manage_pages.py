"""Admin pages: participants (with their recorded consent), caregiver accounts, and which
caregiver looks after whom. The API refuses caregivers (403), which shows as "not allowed"."""

from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response

from server.dashboard.api_client import ApiError
from server.dashboard.context import PREFIX, Page, page

router = APIRouter(prefix=f"{PREFIX}/manage", include_in_schema=False)


async def _people_page(p: Page, status: int = 200, error: str | None = None) -> Response:
    await p.api.get("/api/staff")  # admins only: a caregiver gets "not allowed" here too
    return p.render("manage_participants.html", status=status, error=error, people=await p.api.get("/api/participants"))


@router.get("/participants")
@page
async def participants(p: Page) -> Response:
    return await _people_page(p)


@router.post("/participants")
@page
async def add_participant(p: Page) -> Response:
    form = await p.request.form()
    try:
        await p.api.post(
            "/api/participants",
            json={"display_name": str(form.get("display_name", "")), "consent": form.get("consent") == "yes"},
        )
    except ApiError as exc:
        if exc.status != 422:
            raise
        return await _people_page(p, 422, "manage.error.name")
    return RedirectResponse(f"{PREFIX}/manage/participants", status_code=303)


@router.post("/participants/{participant_id}/consent")
@page
async def set_consent(p: Page, participant_id: int) -> Response:
    form = await p.request.form()
    await p.api.call("PATCH", f"/api/participants/{participant_id}", json={"consent": form.get("consent") == "yes"})
    return RedirectResponse(f"{PREFIX}/manage/participants", status_code=303)


async def _staff_page(p: Page, status: int = 200, error: str | None = None) -> Response:
    staff = await p.api.get("/api/staff")
    caregivers = [s for s in staff if s["role"] == "caregiver"]
    assigned = {s["id"]: await p.api.get(f"/api/staff/{s['id']}/participants") for s in caregivers}
    return p.render(
        "manage_caregivers.html",
        status=status,
        error=error,
        caregivers=caregivers,
        assigned=assigned,
        people=await p.api.get("/api/participants"),
    )


@router.get("/caregivers")
@page
async def caregivers(p: Page) -> Response:
    return await _staff_page(p)


@router.post("/caregivers")
@page
async def add_caregiver(p: Page) -> Response:
    form = await p.request.form()
    body = {k: str(form.get(k, "")) for k in ("username", "display_name", "password")}
    try:
        await p.api.post("/api/staff", json={**body, "role": "caregiver"})
    except ApiError as exc:
        if exc.status not in (409, 422):
            raise
        return await _staff_page(
            p, exc.status, "error.username_taken" if exc.status == 409 else "manage.error.caregiver"
        )
    return RedirectResponse(f"{PREFIX}/manage/caregivers", status_code=303)


@router.post("/caregivers/{staff_id}/participants")
@page
async def assign(p: Page, staff_id: int) -> Response:
    form = await p.request.form()
    try:
        participant_id = int(str(form.get("participant", "")))
    except ValueError:
        return await _staff_page(p, 422, "manage.error.choose")
    await p.api.put(f"/api/staff/{staff_id}/participants/{participant_id}")
    return RedirectResponse(f"{PREFIX}/manage/caregivers", status_code=303)


@router.post("/caregivers/{staff_id}/participants/{participant_id}/remove")
@page
async def unassign(p: Page, staff_id: int, participant_id: int) -> Response:
    await p.api.call("DELETE", f"/api/staff/{staff_id}/participants/{participant_id}")
    return RedirectResponse(f"{PREFIX}/manage/caregivers", status_code=303)
