"""A session closing a phone's socket while the phone's own handler ends (its next message found
the connection closed) must still send the close frame with the session's code: the handler may
not return, and the server drop the connection, before that frame is out."""

from __future__ import annotations

import asyncio

from starlette.websockets import WebSocketState

from server.protocol.errors import CloseCode, ErrorCode
from server.protocol.messages import ErrorMessage
from server.realtime.connection import Connection


class _Socket:
    """Starlette's WebSocket as Connection uses it; each send takes a turn of the event loop."""

    def __init__(self) -> None:
        self.application_state = WebSocketState.CONNECTED
        self.sent: list[str] = []
        self.closed_with: tuple[int, str | None] | None = None

    async def send_text(self, text: str) -> None:
        await asyncio.sleep(0)
        self.sent.append(text)

    async def close(self, code: int, reason: str | None = None) -> None:
        await asyncio.sleep(0)
        self.closed_with = (code, reason)
        self.application_state = WebSocketState.DISCONNECTED


def test_the_close_frame_is_sent_before_the_handler_that_waits_for_it_returns() -> None:
    async def scenario() -> tuple[_Socket, tuple[int, str | None] | None, BaseException | None]:
        ws = _Socket()
        conn = Connection(ws)  # type: ignore[arg-type]
        conn.send("feedback")
        final = ErrorMessage(code=ErrorCode.GAME_FAILED, message="the game stopped", fatal=True)
        closing = asyncio.create_task(conn.close(CloseCode.SESSION_ENDED, final))
        await asyncio.sleep(0)  # the session's close is under way ...
        await conn.wait_closed()  # ... when the phone's handler ends
        frame = ws.closed_with  # what the phone has got when the handler returns
        error = (await asyncio.gather(closing, return_exceptions=True))[0]
        return ws, frame, error

    ws, frame, error = asyncio.run(scenario())
    assert error is None, repr(error)  # before: CancelledError (the close itself was cancelled)
    assert frame == (CloseCode.SESSION_ENDED, ErrorCode.GAME_FAILED.value)
    assert ws.sent[0] == "feedback" and '"game_failed"' in ws.sent[1]


def test_a_handler_whose_peer_went_away_does_not_wait() -> None:
    async def scenario() -> _Socket:
        ws = _Socket()
        conn = Connection(ws)  # type: ignore[arg-type]
        await asyncio.wait_for(conn.wait_closed(), timeout=1.0)  # no close under way: at once
        return ws

    assert asyncio.run(scenario()).closed_with is None
