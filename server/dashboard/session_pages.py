"""Staff pages to run a session: the list (paged by the API), a form (game, exercise, players, the
game's settings such as tempo, with their ranges), and the run page with each player's join code
and QR code, the display link and the live status of phones and players.

The live status comes from the display WebSocket (docs/protocol.md) with the session's display
token; the token is shown once, at creation, so it travels in the run page's URL fragment (never
sent to the server, kept by the browser for reloads of that tab).
"""

import math
from urllib.parse import quote

import segno
from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response
from markupsafe import Markup

from server.dashboard.api_client import ApiError
from server.dashboard.context import PREFIX, Page, page
from server.dashboard.i18n import error_text

router = APIRouter(prefix=PREFIX, include_in_schema=False)
SESSIONS_PER_PAGE = 20
# A game's refusal of a setting (server/games, `GameConfigError.code`) -> the setting it is about.
OPTION_OF_ERROR = {
    "game.error.tempo": "tempo_bpm",
    "game.error.gates": "gates",
    "game.error.moles": "moles",
    "game.error.rounds": "rounds",
}


def qr_svg(url: str) -> Markup:
    """The join link as an inline SVG QR code (segno writes only the modules: no script, no text)."""
    return Markup(segno.make(url, error="m").svg_inline(scale=6, border=2, dark="#000", light="#fff"))


@router.get("/sessions")
@page
async def sessions(p: Page, page_no: int = 1) -> Response:
    page_no = max(1, page_no)
    shown, total = await p.api.page(
        "/api/sessions", params={"offset": (page_no - 1) * SESSIONS_PER_PAGE, "limit": SESSIONS_PER_PAGE}
    )
    pages = max(1, -(-total // SESSIONS_PER_PAGE))
    if page_no > pages:  # past the end: show the last page
        return RedirectResponse(f"{PREFIX}/sessions?page_no={pages}", status_code=303)
    return p.render("sessions.html", sessions=shown, page_no=page_no, pages=pages)


async def _form(
    p: Page, status: int = 200, error: str | None = None, option: dict | None = None, chosen: dict | None = None
) -> Response:
    """The form; `error` a catalogue key (`error.CODE`: an API code), `option` the setting it is about."""
    message = None
    if error and option:
        message = p.t(
            error,
            label=p.t(f"option.{option['name']}"),
            minimum=f"{option['minimum']:g}",
            maximum=f"{option['maximum']:g}",
        )
    elif error:
        message = error_text(p.t, error.removeprefix("error.")) if error.startswith("error.") else p.t(error)
    return p.render(
        "session_new.html",
        status=status,
        error=message,
        chosen=chosen or {},
        games=await p.api.get("/api/games"),
        options=await p.api.get("/api/game-options"),
        templates=await p.api.get("/api/templates"),
        people=await p.api.get("/api/participants"),
    )


def _number(raw: str, integer: bool) -> float | int:
    """A typed setting (a decimal comma accepted); ValueError unless finite, and whole for counts."""
    value = float(raw.replace(",", "."))
    if not math.isfinite(value):
        raise ValueError(raw)
    if integer:
        if not value.is_integer():
            raise ValueError(raw)
        return int(value)
    return value


@router.get("/sessions/new")
@page
async def new_session(p: Page) -> Response:
    return await _form(p)


@router.post("/sessions")
@page
async def create_session(p: Page) -> Response:
    form = await p.request.form()
    try:
        chosen = [int(v) for v in form.getlist("participant") if isinstance(v, str)]  # not a file
    except ValueError:
        chosen = []
    game = str(form.get("game", "exercise"))
    typed = {k: str(v).strip() for k, v in form.items() if k.startswith(f"{game}.") and str(v).strip()}
    typed["game"] = game
    if not chosen:
        return await _form(p, 422, "session.error.no_players", chosen=typed)
    body: dict = {"game": game, "participants": chosen}
    if game == "exercise" and form.get("template"):  # the games have no exercise template
        body["template"] = str(form["template"])
    offered = {o["name"]: o for o in (await p.api.get("/api/game-options")).get(game, [])}
    options = {}
    for name, option in offered.items():
        raw = typed.get(f"{game}.{name}")
        if raw is None:
            continue
        try:
            options[name] = _number(raw, option["integer"])
        except ValueError:
            return await _form(p, 422, "session.error.option", option, typed)
    if options:
        body["options"] = options
    try:
        created = await p.api.post("/api/sessions", json=body)
    except ApiError as exc:
        if exc.status != 422:
            raise
        option = offered.get(OPTION_OF_ERROR.get(exc.code, ""))
        return await _form(p, 422, "session.error.option" if option else f"error.{exc.code}", option, typed)
    return RedirectResponse(
        f"{PREFIX}/sessions/{created['id']}#display={quote(created['display_token'])}", status_code=303
    )


@router.get("/sessions/{session_id}")
@page
async def run_session(p: Page, session_id: int, error: str = "") -> Response:
    session = await p.api.get(f"/api/sessions/{session_id}")
    qr = {pl["slot"]: qr_svg(pl["join_url"]) for pl in session["players"]}
    live_texts = {
        k: p.t(f"live.{k}")
        for k in (
            "connected",
            "away",
            "no_token",
            "connecting",
            "live",
            "closed",
            "fps",
            "in_pose",
            "calibrated",
            "none",
            "mode.keypoints",
            "mode.pictures",
            "second_camera",
            *(f"status.{s}" for s in ("waiting", "calibrating", "tracking", "no_person", "bad_input", "left")),
        )
    }
    displays = await p.api.get("/api/displays")
    counts: dict[int, int] = {}
    if session["status"] == "ended":  # the page is its summary now (issue 18)
        for result in await p.api.get(f"/api/sessions/{session_id}/results"):
            counts[result["participant_id"]] = counts.get(result["participant_id"], 0) + 1
    return p.render(
        "session_run.html",
        session=session,
        qr=qr,
        live_texts=live_texts,
        displays=displays,
        counts=counts,
        display_error=error_text(p.t, error) if error else None,
    )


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
