"""Staff pages to run a session: the list, a form (game, exercise, players), and the run page with
each player's join code and QR code, the display link and the live status of phones and players.

The live status comes from the display WebSocket (docs/protocol.md) with the session's display
token; the token is shown once, at creation, so it travels in the run page's URL fragment (never
sent to the server, kept by the browser for reloads of that tab).
"""

from urllib.parse import quote

import segno
from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response
from markupsafe import Markup

from server.dashboard.api_client import ApiError
from server.dashboard.context import PREFIX, Page, page

router = APIRouter(prefix=PREFIX, include_in_schema=False)
SESSIONS_PER_PAGE = 20


def qr_svg(url: str) -> Markup:
    """The join link as an inline SVG QR code (segno writes only the modules: no script, no text)."""
    return Markup(segno.make(url, error="m").svg_inline(scale=6, border=2, dark="#000", light="#fff"))


@router.get("/sessions")
@page
async def sessions(p: Page, page_no: int = 1) -> Response:
    rows = sorted(await p.api.get("/api/sessions"), key=lambda s: s["id"], reverse=True)
    pages = max(1, -(-len(rows) // SESSIONS_PER_PAGE))
    page_no = min(max(1, page_no), pages)
    shown = rows[(page_no - 1) * SESSIONS_PER_PAGE:page_no * SESSIONS_PER_PAGE]
    return p.render("sessions.html", sessions=shown, page_no=page_no, pages=pages)


async def _form(p: Page, status: int = 200, error: str | None = None) -> Response:
    return p.render("session_new.html", status=status, error=error,
                    games=await p.api.get("/api/games"),
                    templates=await p.api.get("/api/templates"),
                    people=await p.api.get("/api/participants"))


@router.get("/sessions/new")
@page
async def new_session(p: Page) -> Response:
    return await _form(p)


@router.post("/sessions")
@page
async def create_session(p: Page) -> Response:
    form = await p.request.form()
    try:
        chosen = [int(v) for v in form.getlist("participant")]
    except ValueError:
        chosen = []
    if not chosen:
        return await _form(p, 422, "session.error.no_players")
    body = {"game": str(form.get("game", "exercise")), "participants": chosen}
    if form.get("template"):
        body["template"] = str(form["template"])
    try:
        created = await p.api.post("/api/sessions", json=body)
    except ApiError as exc:
        if exc.status != 422:
            raise
        return await _form(p, 422, f"error.{exc.code}")
    return RedirectResponse(f"{PREFIX}/sessions/{created['id']}#display={quote(created['display_token'])}",
                            status_code=303)


@router.get("/sessions/{session_id}")
@page
async def run_session(p: Page, session_id: int) -> Response:
    session = await p.api.get(f"/api/sessions/{session_id}")
    qr = {pl["slot"]: qr_svg(pl["join_url"]) for pl in session["players"]}
    live_texts = {k: p.t(f"live.{k}") for k in (
        "connected", "away", "no_token", "connecting", "live", "closed", "fps", "in_pose", "calibrated",
        *(f"status.{s}" for s in ("waiting", "calibrating", "tracking", "no_person", "bad_input", "left")))}
    return p.render("session_run.html", session=session, qr=qr, live_texts=live_texts)


@router.post("/sessions/{session_id}/players/{slot}/code")
@page
async def renew_code(p: Page, session_id: int, slot: int) -> Response:
    await p.api.post(f"/api/sessions/{session_id}/players/{slot}/code")
    return RedirectResponse(f"{PREFIX}/sessions/{session_id}", status_code=303)


@router.post("/sessions/{session_id}/end")
@page
async def end_session(p: Page, session_id: int) -> Response:
    await p.api.post(f"/api/sessions/{session_id}/end")
    return RedirectResponse(f"{PREFIX}/sessions/{session_id}", status_code=303)
