"""`/dashboard/devices`: how to make phones, tablets and the display PC trust the centre's https
(server/tls.py, `taiso serve --centre`): the CA certificate to download, a QR code of its link for
phones, its fingerprint to compare, and a short guide per platform."""

from fastapi import APIRouter
from fastapi.responses import Response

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
    return p.render("devices.html", ca=True, download=download, qr=qr_svg(download), platforms=PLATFORMS,
                    fingerprint=fingerprint(ca), phone_url=f"{base}/capture")
