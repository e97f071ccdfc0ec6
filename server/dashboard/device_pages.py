"""Big screens and phones. The session page's big-screen forms: show the session on a kiosk
display by its pairing code (or move one here), and a new display token at any time.

`/dashboard/devices`: how to make phones, tablets and the display PC trust the centre's https
(server/tls.py, `taiso serve --centre`): the CA certificate to download, a QR code of its link for
phones, its fingerprint to compare, and a short guide per platform."""

from urllib.parse import quote

from fastapi import APIRouter
from fastapi.responses import RedirectResponse, Response

from server.dashboard.api_client import ApiError
from server.dashboard.context import PREFIX, Page, page
from server.dashboard.session_pages import qr_svg
from server.tls import fingerprint, lan_urls

router = APIRouter(prefix=PREFIX, include_in_schema=False)
PLATFORMS = ("iphone", "android", "pc")


def server_base(p: Page) -> str:
    """The address other devices reach this server at: the one this browser used, unless that is
    this machine only (localhost), then the machine's LAN address."""
    url = p.request.base_url
    if url.hostname in ("127.0.0.1", "localhost", "::1"):
        return lan_urls("0.0.0.0", url.port or (443 if url.scheme == "https" else 80), url.scheme == "https")[0]
    return str(url).rstrip("/")


@router.get("/devices")
@page
async def devices(p: Page) -> Response:
    ca = p.request.app.state.settings.centre_ca
    if ca is None or not ca.is_file():
        return p.render("devices.html", ca=None, platforms=PLATFORMS)
    base = server_base(p)
    download = f"{base}/centre-ca.crt"
    return p.render(
        "devices.html",
        ca=True,
        download=download,
        qr=qr_svg(download),
        platforms=PLATFORMS,
        fingerprint=fingerprint(ca),
        phone_url=f"{base}/capture",
    )


@router.post("/sessions/{session_id}/displays")
@page
async def attach_display(p: Page, session_id: int) -> Response:
    code = "".join(ch for ch in str((await p.request.form()).get("code", "")) if ch.isdigit())
    try:
        await p.api.post(f"/api/sessions/{session_id}/displays", json={"code": code})
    except ApiError as exc:
        if exc.code not in ("pairing_code_unknown", "session_ended", "invalid_request"):
            raise
        error = "session_ended" if exc.code == "session_ended" else "pairing_code_unknown"  # a typo: not 6 digits
        return RedirectResponse(f"{PREFIX}/sessions/{session_id}?error={quote(error)}#big-screen", status_code=303)
    return RedirectResponse(f"{PREFIX}/sessions/{session_id}#big-screen", status_code=303)


@router.post("/sessions/{session_id}/display-token")
@page
async def new_display_token(p: Page, session_id: int) -> Response:
    token = (await p.api.post(f"/api/sessions/{session_id}/display-token"))["display_token"]
    return RedirectResponse(f"{PREFIX}/sessions/{session_id}#display={quote(token)}", status_code=303)
