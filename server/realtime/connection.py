"""One WebSocket with a bounded outbox and its own sender task, so a slow client never blocks the
session hub: when its outbox is full, replaceable messages (feedback, acks) are dropped."""

from __future__ import annotations

import asyncio
import contextlib
import logging

from pydantic import BaseModel
from starlette.websockets import WebSocket, WebSocketState

from server.protocol.messages import ErrorMessage, dump

log = logging.getLogger(__name__)
OUTBOX_LIMIT = 256


class Connection:
    def __init__(self, ws: WebSocket) -> None:
        self.ws = ws
        self._outbox: asyncio.Queue[str | None] = asyncio.Queue(OUTBOX_LIMIT)
        self._sender = asyncio.create_task(self._send_loop())
        self.closed = False
        self._closing: asyncio.Task | None = None  # close() under way (wait_closed lets it finish)

    async def _send_loop(self) -> None:
        while True:
            text = await self._outbox.get()
            if text is None:
                return
            try:
                await self.ws.send_text(text)
            except Exception:  # the peer went away; the receive loop notices and cleans up
                self.closed = True
                return

    @property
    def backlog(self) -> int:
        """Messages queued but not yet handed to the socket."""
        return self._outbox.qsize()

    def send(self, msg: BaseModel | str) -> None:
        if self.closed:
            return
        text = msg if isinstance(msg, str) else dump(msg)
        try:
            self._outbox.put_nowait(text)
        except asyncio.QueueFull:  # the client stopped reading; the grace timer will sort it out
            log.debug("outbox full, message dropped for %s", self.ws.client)

    async def close(self, code: int, final: ErrorMessage | None = None) -> None:
        """Send `final` (if any) after everything queued, then close with `code` (and the final
        error's code as the close reason: a client that drops what arrived with the close, like
        Godot's WebSocketPeer, still learns why)."""
        if self.closed:
            return
        if final is not None:
            with contextlib.suppress(asyncio.QueueFull):
                self._outbox.put_nowait(dump(final))
        self.closed = True
        with contextlib.suppress(asyncio.QueueFull):
            self._outbox.put_nowait(None)
        self._closing = asyncio.current_task()
        with contextlib.suppress(Exception):
            await asyncio.wait_for(self._sender, timeout=2.0)
        if self.ws.application_state != WebSocketState.DISCONNECTED:
            with contextlib.suppress(Exception):
                await self.ws.close(code, final.code.value if final is not None else None)

    async def wait_closed(self) -> None:
        """End the sender once the socket's handler is done. A close that the session started is
        let finish first: the handler returning would drop the connection before its close frame
        (and the phone would see a lost connection, not why its session ended)."""
        closing = self._closing
        if closing is not None and closing is not asyncio.current_task() and not closing.done():
            with contextlib.suppress(Exception):
                await asyncio.wait_for(asyncio.shield(closing), timeout=3.0)
        self._sender.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await self._sender
