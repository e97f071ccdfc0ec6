"""`/ws/display`: a big-screen display subscribes to one session with its display token and then
receives snapshots at the session's snapshot rate. `last_seq` on re-subscribe replays the events
it missed (from a bounded buffer)."""

from __future__ import annotations

import asyncio
import logging
import time

from fastapi import APIRouter, WebSocket
from starlette.websockets import WebSocketDisconnect

from server.db import sessions as sessions_db
from server.db.engine import UNREACHABLE
from server.protocol.errors import CloseCode, ErrorCode
from server.protocol.messages import (
    PingMessage,
    Pong,
    ProtocolError,
    Subscribed,
    SubscribeMessage,
    parse_display,
)
from server.realtime.admission import MessageRate, client_address, refuse_at_the_door, size_problem
from server.realtime.connection import Connection
from server.realtime.hub import LiveSession, SessionHub
from server.realtime.transport import PREJOIN_BYTES, hang_up

log = logging.getLogger(__name__)
router = APIRouter()


async def _subscribe(ws: WebSocket, hub: SessionHub, conn: Connection) -> LiveSession | None:
    try:
        try:
            message = await asyncio.wait_for(ws.receive(), hub.settings.join_timeout_s)
        except TimeoutError:
            raise ProtocolError(
                ErrorCode.JOIN_TIMEOUT,
                f"no subscribe within {hub.settings.join_timeout_s:g} s",
                close_code=CloseCode.NOT_JOINED,
            ) from None
        if message["type"] == "websocket.disconnect":
            return None
        raw = message.get("text")
        if (too_big := size_problem(raw or message.get("bytes") or b"", PREJOIN_BYTES, fatal=True)) is not None:
            raise too_big
        if raw is None:
            raise ProtocolError(ErrorCode.NOT_JOINED, "send a subscribe message first", close_code=CloseCode.NOT_JOINED)
        try:
            msg = parse_display(raw)
        except ProtocolError as exc:
            exc.close_code = (
                CloseCode.PROTOCOL_VERSION if exc.code == ErrorCode.PROTOCOL_VERSION else CloseCode.NOT_JOINED
            )
            raise
        if not isinstance(msg, SubscribeMessage):
            raise ProtocolError(ErrorCode.NOT_JOINED, f"first message was {msg.type!r}", msg.id, CloseCode.NOT_JOINED)
        paired = ws.app.state.pairings.may_watch(msg.token, msg.session)
        valid = await asyncio.to_thread(hub.with_db, sessions_db.display_token_valid, msg.session, msg.token, paired)
        live = await hub.get(msg.session) if valid else None
        if live is None:
            raise ProtocolError(ErrorCode.DISPLAY_TOKEN_INVALID, ref=msg.id, close_code=CloseCode.AUTH_FAILED)
        codes = await asyncio.to_thread(hub.with_db, sessions_db.join_codes, live.id)
        names = await asyncio.to_thread(hub.with_db, sessions_db.player_names, live.id)
    except ProtocolError as exc:
        await conn.close(exc.close_code or CloseCode.NOT_JOINED, exc.to_message())
        return None
    except UNREACHABLE:  # the display retries (it reconnects on any other close)
        log.warning("a display could not subscribe: the database is unavailable")
        await conn.close(
            CloseCode.TRY_AGAIN_LATER,
            ProtocolError(ErrorCode.DATABASE_UNAVAILABLE, close_code=CloseCode.TRY_AGAIN_LATER).to_message(),
        )
        return None
    replayed = live.subscribe(conn, msg.last_seq)
    conn.send(
        Subscribed(
            session=live.id,
            game=live.game,
            snapshot_hz=hub.settings.snapshot_hz,
            grace_s=hub.settings.grace_s,
            replayed=replayed,
            join_codes=codes,
            player_names=names,
        )
    )
    return live


@router.websocket("/ws/display")
async def display(ws: WebSocket) -> None:
    hub: SessionHub = ws.app.state.hub
    if await refuse_at_the_door(ws, hub):
        return
    address, live = client_address(ws), None
    try:
        await ws.accept()
        conn = Connection(ws)
        live = await _subscribe(ws, hub, conn)
        if live is None:
            await conn.wait_closed()
            return
        hub.sockets.joined(address)
        await _serve_display(ws, hub, conn, live)
    finally:
        hub.sockets.closed(address, live is not None)


async def _serve_display(ws: WebSocket, hub: SessionHub, conn: Connection, live: LiveSession) -> None:
    """A display only pings: its messages stay under the pre-join limit (the transport's too)."""
    rate = MessageRate(hub.settings.ws_messages_per_s)
    try:
        while not conn.closed:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                break
            if not rate.allow():
                log.warning("session %s: a display sent more than %g messages a second; closed", live.id, rate.rate)
                await conn.close(
                    CloseCode.TOO_MANY_MESSAGES,
                    ProtocolError(ErrorCode.TOO_MANY_MESSAGES, close_code=CloseCode.TOO_MANY_MESSAGES).to_message(),
                )
                hang_up(ws)  # what it sends meanwhile is not worth parsing
                break
            try:
                raw = message.get("text") or message.get("bytes") or b""
                if (too_big := size_problem(raw, PREJOIN_BYTES, fatal=False)) is not None:
                    raise too_big
                msg = parse_display(raw)
                if isinstance(msg, PingMessage):
                    conn.send(Pong(ref=msg.id, server_time=time.time()))
                else:
                    raise ProtocolError(ErrorCode.ALREADY_JOINED, ref=msg.id)
            except ProtocolError as exc:
                conn.send(exc.to_message())
    except WebSocketDisconnect:
        pass
    finally:
        live.unsubscribe(conn)
        await conn.wait_closed()
