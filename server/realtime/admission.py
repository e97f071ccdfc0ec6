"""Who may open `/ws/*` and how much a socket may send (docs/server.md, "Abuse limits").

- `Origin`: browsers send it on every WebSocket; a page of another site must not drive a phone's
  or a display's socket. Same origin (the `Host` the request came to) and `TAISO_ALLOWED_ORIGINS`
  pass; no `Origin` at all passes too, since only browsers send one (the Godot display,
  `taiso replay` and other programs do not, and a browser cannot leave it out).
- Sockets per client address: at most `ws_pending_per_address` not yet joined/subscribed, and
  `ws_per_address` in all, so idle sockets cannot use up the server's file descriptors.
- Messages per socket: a token bucket of `ws_messages_per_s`, bursts of two seconds' worth.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

from starlette.responses import PlainTextResponse
from starlette.websockets import WebSocket

from server.protocol.errors import CloseCode, ErrorCode
from server.protocol.messages import ProtocolError
from server.settings import Settings

if TYPE_CHECKING:
    from server.realtime.hub import SessionHub

log = logging.getLogger(__name__)

_DEFAULT_PORTS = {"http": 80, "ws": 80, "https": 443, "wss": 443}


def _host_port(netloc: str, scheme: str) -> tuple[str, int | None] | None:
    try:
        parts = urlsplit(f"//{netloc}")
        return (parts.hostname or "").lower(), parts.port or _DEFAULT_PORTS.get(scheme)
    except ValueError:  # a port that is not a number
        return None


def origin_refusal(ws: WebSocket, allowed: tuple[str, ...]) -> str | None:
    """Why this socket's `Origin` is refused, or None when it may connect."""
    origin = ws.headers.get("origin")
    if origin is None:
        return None
    if origin.rstrip("/").lower() in allowed:
        return None
    parts = urlsplit(origin)
    if parts.scheme in ("http", "https"):
        theirs = _host_port(parts.netloc, parts.scheme)
        ours = _host_port(ws.headers.get("host", ""), ws.url.scheme)
        if theirs is not None and theirs == ours:
            return None
    return f"origin {origin[:100]!r} is not this server's"


class AddressCaps:
    """Open sockets per client address: all of them, and those not yet joined."""

    def __init__(self, settings: Settings) -> None:
        self.pending_limit = settings.ws_pending_per_address
        self.total_limit = settings.ws_per_address
        self.pending: Counter[str] = Counter()
        self.total: Counter[str] = Counter()

    def admit(self, address: str) -> str | None:
        """Count a new socket in; why it is refused (nothing counted), or None."""
        if self.total[address] >= self.total_limit:
            return f"{self.total[address]} sockets open from this address"
        if self.pending[address] >= self.pending_limit:
            return f"{self.pending[address]} sockets from this address have not joined yet"
        self.total[address] += 1
        self.pending[address] += 1
        return None

    def joined(self, address: str) -> None:
        self._drop(self.pending, address)

    def closed(self, address: str, joined: bool) -> None:
        self._drop(self.total, address)
        if not joined:
            self._drop(self.pending, address)

    @staticmethod
    def _drop(counter: Counter[str], address: str) -> None:
        counter[address] -= 1
        if counter[address] <= 0:
            del counter[address]


class MessageRate:
    """A token bucket: `rate` messages a second on average, bursts of `2 * rate`."""

    def __init__(self, rate: float) -> None:
        self.rate = rate
        self.burst = max(1.0, 2.0 * rate)
        self.tokens = self.burst
        self.last = time.monotonic()

    def allow(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.last) * self.rate)
        self.last = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


def client_address(ws: WebSocket) -> str:
    return ws.client.host if ws.client else "?"


def size_problem(raw: str | bytes, limit: int, fatal: bool) -> ProtocolError | None:
    """A message above `limit` bytes, refused before it is parsed (the transport refuses most
    of them from their frame header already; this covers servers without that hook)."""
    if len(raw) <= limit:
        return None
    return ProtocolError(
        ErrorCode.MESSAGE_TOO_LARGE, f"{len(raw)} bytes, limit {limit}", close_code=CloseCode.TOO_BIG if fatal else None
    )


async def refuse_at_the_door(ws: WebSocket, hub: SessionHub) -> bool:
    """Origin and per-address socket limits, answered with an HTTP refusal before the socket is
    accepted (browsers report 1006, phones and displays retry later). True when refused."""
    address = client_address(ws)
    problem = origin_refusal(ws, hub.settings.allowed_origins)
    status = 403
    if problem is None:
        problem = hub.sockets.admit(address)
        status = 429
    if problem is None:
        return False
    log.info("refused a %s socket from %s: %s", ws.url.path, address, problem)
    if "websocket.http.response" in ws.scope.get("extensions", {}):
        await ws.send_denial_response(PlainTextResponse(problem + "\n", status_code=status))
    else:  # a server without HTTP refusals answers 403
        await ws.close(CloseCode.NOT_JOINED)
    return True
