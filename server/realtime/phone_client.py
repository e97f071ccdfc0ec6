"""A phone in software: plays a recorded keypoint stream to `/ws/capture` (used by
`taiso replay`, the contract tests and the load benchmark).

One WebSocket per camera of the stream, all with the same join code (one player, several views).
`speed` scales the stream's own timestamps (1 = real time); `lockstep` instead sends each frame
only after the previous one was acknowledged, which loses nothing and is deterministic, and at
most LOCKSTEP_MAX_PER_S frames a second: a server that acks faster than its own message-rate
limit (100 a second by default) would otherwise close the socket (4008) mid-stream.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import websockets

from server.protocol.messages import PROTOCOL_VERSION
from server.protocol.stream import FrameLine, read_stream

ACK_TIMEOUT_S = 30.0
LOCKSTEP_MAX_PER_S = 80.0  # below the server's default ws_messages_per_s (100), which is per socket


class ReplayError(RuntimeError):
    """The server refused the phone (its error code and sentence are in the message)."""

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code


@dataclass
class ReplayReport:
    sent: int = 0
    acked: int = 0
    dropped: int = 0
    skipped_lines: int = 0
    errors: list[str] = field(default_factory=list)
    statuses: dict[str, int] = field(default_factory=dict)
    welcome: dict[str, dict] = field(default_factory=dict)


class _Phone:
    def __init__(self, ws: websockets.ClientConnection, camera: str, report: ReplayReport):
        self.ws = ws
        self.camera = camera
        self.report = report
        self.waiting: dict[str, asyncio.Future] = {}
        self.reader = asyncio.create_task(self._read())

    async def _read(self) -> None:
        with contextlib.suppress(websockets.ConnectionClosed):
            async for raw in self.ws:
                msg = json.loads(raw)
                kind = msg.get("type")
                if kind == "ack":
                    self.report.acked += 1
                    self.report.dropped += len(msg["dropped"])
                elif kind == "feedback":
                    self.report.statuses[msg["status"]] = self.report.statuses.get(msg["status"], 0) + 1
                elif kind == "error":
                    self.report.errors.append(msg["code"])
                fut = self.waiting.pop(msg.get("ref") or "", None) if kind in ("ack", "error") else None
                if fut is not None and not fut.done():
                    fut.set_result(msg)
        for fut in self.waiting.values():  # the server went away: nothing more will answer
            if not fut.done():
                fut.set_exception(
                    ReplayError(
                        "connection_closed",
                        f"the server closed the connection (code {self.ws.close_code}) after {self.report.sent} frames",
                    )
                )

    async def send(self, line: FrameLine, wait: bool) -> None:
        ref = f"{self.camera}-{line.frame}"
        payload = {
            "type": "keypoints",
            "v": PROTOCOL_VERSION,
            "id": ref,
            **line.model_dump(include={"camera", "t", "frame", "people"}, exclude_none=True),
        }
        fut = asyncio.get_running_loop().create_future() if wait else None
        if fut is not None:
            self.waiting[ref] = fut
        await self.ws.send(json.dumps(payload))
        self.report.sent += 1
        if fut is not None:
            await asyncio.wait_for(fut, ACK_TIMEOUT_S)


async def _join(url: str, code: str, camera: dict, player: int | None, report: ReplayReport) -> _Phone:
    ws = await websockets.connect(url, max_size=2**24)
    join = {"type": "join", "v": PROTOCOL_VERSION, "id": "join", "code": code, "camera": camera}
    if player is not None:
        join["player"] = player
    await ws.send(json.dumps(join))
    reply = json.loads(await ws.recv())
    if reply.get("type") != "welcome":
        await ws.close()
        raise ReplayError(reply.get("code", "unexpected"), reply.get("message", str(reply)))
    report.welcome[camera["id"]] = reply
    return _Phone(ws, camera["id"], report)


async def replay(
    path: Path | str,
    url: str,
    code: str,
    *,
    speed: float = 1.0,
    lockstep: bool = False,
    player: int | None = None,
    leave: bool = True,
) -> ReplayReport:
    """Play the stream; a server that refuses, goes away or stops answering is a ReplayError
    with a sentence for the command line (not a traceback)."""
    if not url.startswith(("ws://", "wss://")):
        raise ReplayError(
            "bad_url",
            f"--url must start with ws:// or wss:// (for example ws://127.0.0.1:8000/ws/capture), not {url!r}",
        )
    stream = read_stream(path)
    report = ReplayReport(skipped_lines=len(stream.issues))
    try:
        return await _play(stream, url, code, report, speed, lockstep, player, leave)
    except websockets.InvalidStatus as exc:
        raise ReplayError(
            "refused", f"the server refused the WebSocket at {url} (HTTP {exc.response.status_code})"
        ) from None
    except websockets.InvalidURI as exc:
        raise ReplayError("bad_url", str(exc)) from None
    except websockets.ConnectionClosed as exc:
        why = f"code {exc.rcvd.code}" if exc.rcvd else "without a close frame: did it stop?"
        raise ReplayError(
            "connection_closed", f"the server closed the connection ({why}) after {report.sent} frames"
        ) from None
    except TimeoutError:
        raise ReplayError(
            "timeout", f"no answer from the server within {ACK_TIMEOUT_S:g} s after {report.sent} frames"
        ) from None


async def _play(
    stream, url: str, code: str, report: ReplayReport, speed: float, lockstep: bool, player: int | None, leave: bool
) -> ReplayReport:
    phones: dict[str, _Phone] = {}
    try:
        for cam in stream.header.cameras:
            phones[cam.id] = await _join(url, code, cam.model_dump(exclude_none=True), player, report)
        start = time.perf_counter()
        t0 = stream.frames[0].t if stream.frames else 0.0
        for i, line in enumerate(stream.frames):
            if lockstep:
                delay = i / LOCKSTEP_MAX_PER_S - (time.perf_counter() - start)
            else:
                delay = (line.t - t0) / speed - (time.perf_counter() - start) if speed > 0 else 0.0
            if delay > 0:
                await asyncio.sleep(delay)
            await phones[line.camera].send(line, wait=lockstep)
        if leave:
            for phone in phones.values():
                await phone.ws.send(json.dumps({"type": "leave", "v": PROTOCOL_VERSION}))
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(phone.reader, ACK_TIMEOUT_S)
    finally:
        for phone in phones.values():
            await phone.ws.close()
            phone.reader.cancel()
    return report
