"""uvicorn's protocols with Taiso's limits: an HTTP connection must say something, and a WebSocket
has a message size limit per connection that the app can raise.

`IdleClosingHttpProtocol` starts uvicorn's keep-alive timer as soon as a connection opens, not only
after a first response: a client that connects and sends nothing is closed after the keep-alive
timeout (5 s) instead of holding a file descriptor for ever (a thousand such sockets used to
exhaust them, and `/healthz` and joins failed).

A socket starts with the small pre-join limit, so a message above it is refused from its frame
header alone (1009), before it is buffered, let alone parsed; once a phone has joined, the
endpoint raises the limit to what a camera picture needs (`set_message_limit`). Servers without
this protocol (tests' ASGI clients) fall back on the endpoint's own size check before parsing.
`hang_up` stops reading a hostile client right after the close frame and drops it a second
later, instead of parsing (and discarding) what it goes on sending for uvicorn's 10 s close
handshake; the second lets the client read the error and close frame before the connection
goes (closing with its data unread would reset the connection and lose them).
"""

from __future__ import annotations

from typing import Any

from starlette.websockets import WebSocket
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol

EXTENSION = "taiso.message_limit"
PREJOIN_BYTES = 8 * 1024  # a join or subscribe message is well under 1 KiB
HANG_UP_S = 1.0


class IdleClosingHttpProtocol(HttpToolsProtocol):
    def connection_made(self, transport: Any) -> None:
        super().connection_made(transport)
        # cancelled by the first bytes received (data_received), like the keep-alive timer itself
        self.timeout_keep_alive_task = self.loop.call_later(self.timeout_keep_alive, self.timeout_keep_alive_handler)


class LimitedWebSocketProtocol(WebSocketsSansIOProtocol):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.conn.max_message_size = min(PREJOIN_BYTES, self.config.ws_max_size)

    def handle_connect(self, event: Any) -> None:
        super().handle_connect(event)
        scope = getattr(self, "scope", None)  # absent when the upgrade was refused
        if scope is not None:
            scope["extensions"][EXTENSION] = {"set": self._set_limit, "hang_up": self._hang_up}

    def _hang_up(self) -> None:
        self.transport.pause_reading()  # what it sends now waits in the kernel, unparsed
        self.loop.call_later(HANG_UP_S, self.transport.close)

    def _set_limit(self, size: int) -> None:
        # websockets reads the limit afresh for every frame it parses.
        self.conn.max_message_size = min(size, self.config.ws_max_size)


def set_message_limit(ws: WebSocket, size: int) -> None:
    """Let this socket's next messages be up to `size` bytes (when the server supports it)."""
    hook = ws.scope.get("extensions", {}).get(EXTENSION)
    if hook is not None:
        hook["set"](size)


def hang_up(ws: WebSocket) -> None:
    """Stop reading this socket and close it in a moment (after what was already written, e.g.
    the close frame)."""
    hook = ws.scope.get("extensions", {}).get(EXTENSION)
    if hook is not None:
        hook["hang_up"]()
