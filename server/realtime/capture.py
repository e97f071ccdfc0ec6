"""`/ws/capture`: a phone joins with a join code, then streams keypoints or camera pictures.

Handshake problems (not a join, bad code, slot taken, other protocol version, no join in time)
close the socket with a documented close code; a bad message after joining gets an error and the
phone goes on. The abuse limits (server/realtime/admission.py) apply before anything is parsed.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time

from fastapi import APIRouter, WebSocket
from starlette.websockets import WebSocketDisconnect

from server.db import sessions as sessions_db
from server.db.engine import UNREACHABLE
from server.protocol.errors import CloseCode, ErrorCode
from server.protocol.messages import (
    FrameRef,
    JoinMessage,
    KeypointsMessage,
    LeaveMessage,
    PingMessage,
    Pong,
    ProtocolError,
    RecalibrateMessage,
    Welcome,
    decode_frame,
    parse_capture,
)
from server.protocol.stream import keypoint_array, keypoint_problem, world_array
from server.realtime.admission import MessageRate, client_address, refuse_at_the_door, size_problem
from server.realtime.connection import Connection
from server.realtime.feeds import CameraFeed, CaptureInput, choose_person
from server.realtime.hub import LiveSession, SessionHub
from server.realtime.transport import PREJOIN_BYTES, hang_up, set_message_limit

log = logging.getLogger(__name__)
router = APIRouter()
TEXT_BYTES = 256 * 1024  # a joined phone's text message: 32 people with 3D landmarks fit

_GUESSES = (ErrorCode.JOIN_CODE_UNKNOWN, ErrorCode.JOIN_CODE_EXPIRED, ErrorCode.WRONG_PLAYER)
_JOIN_REFUSALS = {
    "unknown": ErrorCode.JOIN_CODE_UNKNOWN,
    "expired": ErrorCode.JOIN_CODE_EXPIRED,
    "ended": ErrorCode.SESSION_ENDED,
}


async def _receive(ws: WebSocket) -> str | bytes | None:
    message = await ws.receive()
    if message["type"] == "websocket.disconnect":
        return None
    return message.get("text") if message.get("text") is not None else message.get("bytes")


async def _handshake(ws: WebSocket, hub: SessionHub, conn: Connection) -> tuple[LiveSession, CameraFeed] | None:
    ref: str | None = None
    address = client_address(ws)
    try:
        try:
            raw = await asyncio.wait_for(_receive(ws), hub.settings.join_timeout_s)
        except TimeoutError:
            raise ProtocolError(
                ErrorCode.JOIN_TIMEOUT,
                f"no join within {hub.settings.join_timeout_s:g} s",
                close_code=CloseCode.NOT_JOINED,
            ) from None
        if raw is None:
            return None
        if (too_big := size_problem(raw, PREJOIN_BYTES, fatal=True)) is not None:
            raise too_big
        if isinstance(raw, bytes):
            raise ProtocolError(
                ErrorCode.NOT_JOINED, "send a join message before any picture", close_code=CloseCode.NOT_JOINED
            )
        try:
            msg = parse_capture(raw)
        except ProtocolError as exc:
            exc.close_code = (
                CloseCode.PROTOCOL_VERSION if exc.code == ErrorCode.PROTOCOL_VERSION else CloseCode.NOT_JOINED
            )
            raise
        ref = msg.id
        if not isinstance(msg, JoinMessage):
            raise ProtocolError(ErrorCode.NOT_JOINED, f"first message was {msg.type!r}", msg.id, CloseCode.NOT_JOINED)
        if not hub.join_guard.reserve(address):
            raise ProtocolError(ErrorCode.TOO_MANY_ATTEMPTS, ref=msg.id, close_code=CloseCode.TOO_MANY_ATTEMPTS)
        try:
            grant, refusal = await asyncio.to_thread(hub.with_db, sessions_db.find_join_code, msg.code)
            live = await hub.get(grant.session_id) if grant is not None else None
            if grant is None or live is None:
                code = _JOIN_REFUSALS[refusal or "ended"]
                close = CloseCode.SESSION_ENDED if code == ErrorCode.SESSION_ENDED else CloseCode.AUTH_FAILED
                raise ProtocolError(code, ref=msg.id, close_code=close)
            feed, resumed = await live.join(grant, msg, conn)
        finally:  # a refusal is counted below, in the same step: no await in between
            hub.join_guard.release(address)
    except ProtocolError as exc:
        if exc.code in _GUESSES:
            hub.join_guard.failed(address)
        await conn.close(exc.close_code or CloseCode.NOT_JOINED, exc.to_message())
        return None
    except UNREACHABLE:  # the phone may try again in a moment (the session itself goes on)
        log.warning("a phone could not join: the database is unavailable")
        await conn.close(
            CloseCode.TRY_AGAIN_LATER,
            ProtocolError(ErrorCode.DATABASE_UNAVAILABLE, ref=ref, close_code=CloseCode.TRY_AGAIN_LATER).to_message(),
        )
        return None
    except Exception as exc:  # e.g. the estimator cannot be built: say so, do not crash
        log.exception("join failed")
        await conn.close(
            CloseCode.INTERNAL_ERROR,
            ProtocolError(ErrorCode.ESTIMATION_FAILED, type(exc).__name__, ref, CloseCode.INTERNAL_ERROR).to_message(),
        )
        return None
    conn.send(
        Welcome(
            session=live.id,
            player=feed.slot,
            participant=grant.participant_name,
            camera=feed.camera.id,
            game=live.game,
            template=live.template,
            resume_token=feed.resume_token,
            resumed=resumed,
            grace_s=hub.settings.grace_s,
            max_frame_bytes=hub.settings.max_frame_bytes,
        )
    )
    return live, feed


def _keypoints_input(feed: CameraFeed, msg: KeypointsMessage, conn: Connection) -> CaptureInput:
    if msg.camera != feed.camera.id:
        raise ProtocolError(
            ErrorCode.CAMERA_MISMATCH, f"joined as {feed.camera.id!r}, message names {msg.camera!r}", msg.id
        )
    arrays = []
    for i, person in enumerate(msg.people):
        problem = keypoint_problem(person)
        if problem is not None:
            raise ProtocolError(ErrorCode.KEYPOINTS_SHAPE, f"people.{i}: {problem}", msg.id)
        arrays.append(keypoint_array(person))
    non_finite = sum(1 for p in msg.people for kp in p.keypoints for v in kp if v is not None and not math.isfinite(v))
    if non_finite:
        # Graceful degradation: the joints are masked by the estimator; the phone is told.
        conn.send(
            ProtocolError(
                ErrorCode.KEYPOINTS_NOT_FINITE, f"{non_finite} values are NaN or infinite", msg.id
            ).to_message()
        )
    t = feed.clock.session_time(msg.t, time.monotonic())
    player = choose_person(arrays)
    world = next((world_array(p) for p, a in zip(msg.people, arrays, strict=True) if a is player), None)
    return CaptureInput(
        ref=msg.id,
        frame=FrameRef(camera=msg.camera, frame=msg.frame, t=t, width=feed.camera.width, height=feed.camera.height),
        keypoints=player,
        world=world,
    )


def _frame_input(hub: SessionHub, feed: CameraFeed, data: bytes) -> CaptureInput:
    header, jpeg = decode_frame(data, hub.settings.max_frame_bytes)
    if header.camera != feed.camera.id:
        raise ProtocolError(
            ErrorCode.CAMERA_MISMATCH, f"joined as {feed.camera.id!r}, frame names {header.camera!r}", header.id
        )
    if not hub.detectors.available:
        raise ProtocolError(ErrorCode.DETECTOR_UNAVAILABLE, hub.detectors.reason, header.id)
    t = feed.clock.session_time(header.t, time.monotonic())
    return CaptureInput(
        ref=header.id,
        frame=FrameRef(
            camera=header.camera, frame=header.frame, t=t, width=feed.camera.width, height=feed.camera.height
        ),
        jpeg=jpeg,
    )


@router.websocket("/ws/capture")
async def capture(ws: WebSocket) -> None:
    hub: SessionHub = ws.app.state.hub
    if await refuse_at_the_door(ws, hub):
        return
    address, joined = client_address(ws), None
    try:
        await ws.accept()
        conn = Connection(ws)
        joined = await _handshake(ws, hub, conn)
        if joined is None:
            await conn.wait_closed()
            return
        hub.sockets.joined(address)
        set_message_limit(ws, hub.settings.ws_max_bytes)
        await _serve_phone(ws, hub, conn, *joined)
    finally:
        hub.sockets.closed(address, joined is not None)


async def _serve_phone(ws: WebSocket, hub: SessionHub, conn: Connection, live: LiveSession, feed: CameraFeed) -> None:
    rate = MessageRate(hub.settings.ws_messages_per_s)
    try:
        while not conn.closed:
            raw = await _receive(ws)
            if raw is None:
                break
            if not rate.allow():
                log.warning(
                    "session %s: a phone of player %s sent more than %g messages a second; closed",
                    live.id,
                    feed.slot,
                    rate.rate,
                )
                await conn.close(
                    CloseCode.TOO_MANY_MESSAGES,
                    ProtocolError(ErrorCode.TOO_MANY_MESSAGES, close_code=CloseCode.TOO_MANY_MESSAGES).to_message(),
                )
                hang_up(ws)  # what it sends meanwhile is not worth parsing
                break
            try:
                if isinstance(raw, bytes):
                    live.submit(feed, _frame_input(hub, feed, raw))
                    continue
                if (too_big := size_problem(raw, TEXT_BYTES, fatal=False)) is not None:
                    raise too_big
                msg = parse_capture(raw)
                if isinstance(msg, KeypointsMessage):
                    live.submit(feed, _keypoints_input(feed, msg, conn), msg)
                elif isinstance(msg, PingMessage):
                    conn.send(Pong(ref=msg.id, server_time=time.time()))
                elif isinstance(msg, RecalibrateMessage):
                    await live.recalibrate(feed)
                elif isinstance(msg, LeaveMessage):
                    await live.remove_feed(feed)
                    feed.conn = None
                    await conn.close(CloseCode.NORMAL)
                    break
                elif isinstance(msg, JoinMessage):
                    raise ProtocolError(ErrorCode.ALREADY_JOINED, ref=msg.id)
            except ProtocolError as exc:
                conn.send(exc.to_message())
            except Exception:  # a bug must cost one message, not the phone's connection
                log.exception("session %s: a phone's message failed", live.id)
                conn.send(ProtocolError(ErrorCode.ESTIMATION_FAILED, "server error").to_message())
    except WebSocketDisconnect:
        pass
    finally:
        if feed.conn is conn:
            live.disconnected(feed, conn)
        await conn.wait_closed()
