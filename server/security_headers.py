"""Security headers on every HTTP response (issue 17): no framing, no type sniffing, no referrer,
a content security policy, the camera only for the phone page, and HSTS when served over TLS.

A plain ASGI middleware (not Starlette's BaseHTTPMiddleware): it only adds headers to the
response start, so streamed files and WebSockets pass untouched.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

COMMON = {
    "x-content-type-options": "nosniff",
    "x-frame-options": "DENY",  # older browsers; frame-ancestors below for the others
    "referrer-policy": "no-referrer",  # join codes and session ids stay out of other sites' logs
}
# The dashboard's and API's pages: scripts only from here; inline style attributes (chart bars)
# are allowed, inline scripts are not.
PAGE_POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
# The phone page runs the pose model as WebAssembly (and MediaPipe's loader compiles it), in workers,
# on camera frames it draws to blobs.
CAPTURE_POLICY = (
    "default-src 'self'; script-src 'self' 'wasm-unsafe-eval' 'unsafe-eval'; "
    "worker-src 'self' blob:; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "media-src 'self' blob: mediastream:; connect-src 'self' data: blob:; object-src 'none'; "
    "base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
NO_SENSORS = "accelerometer=(), geolocation=(), gyroscope=(), magnetometer=(), microphone=(), payment=(), usb=()"
HSTS = "max-age=31536000"


def headers_for(path: str, tls: bool) -> dict[str, str]:
    capture = path == "/capture" or path.startswith("/capture/")
    out = {
        **COMMON,
        "content-security-policy": CAPTURE_POLICY if capture else PAGE_POLICY,
        "permissions-policy": f"camera=({'self' if capture else ''}), {NO_SENSORS}",
    }
    if tls:
        out["strict-transport-security"] = HSTS
    return out


class SecurityHeaders:
    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        added = headers_for(scope["path"], tls=scope.get("scheme") == "https")
        extra = [(k.encode(), v.encode()) for k, v in added.items()]

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", [])}
                message["headers"] = [*message.get("headers", []), *(h for h in extra if h[0] not in have)]
            await send(message)

        await self.app(scope, receive, send_with_headers)
