"""Issue 17, row 16: `taiso replay` says what went wrong (an http:// URL, a server that dies)
instead of printing a traceback, and join codes do not reach the access log."""

from __future__ import annotations

import asyncio
import json
import logging
import threading
import time

from fastapi import FastAPI
from websockets.asyncio.server import serve

from server.cli import main
from server.commands.serve import make_server
from server.realtime import phone_client
from server.settings import Settings

STREAM = "tests/data/streams/pose2_forward.jsonl"


def test_an_http_url_is_a_clear_error(capsys) -> None:
    assert main(["replay", STREAM, "--url", "http://127.0.0.1:8000", "--code", "123456"]) == 1
    err = capsys.readouterr().err
    assert "must start with ws:// or wss://" in err and "Traceback" not in err


class _DyingServer:
    """Welcomes the phone, then drops the connection at its first frame (a server that dies)."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        ready = threading.Event()
        self.port = 0

        async def phone(ws) -> None:
            await ws.recv()
            await ws.send(json.dumps({"type": "welcome", "v": 1}))
            await ws.recv()
            ws.transport.abort()

        async def run() -> None:
            async with serve(phone, "127.0.0.1", 0) as server:
                self.port = server.sockets[0].getsockname()[1]
                ready.set()
                await asyncio.Future()

        self.thread = threading.Thread(target=self.loop.run_until_complete, args=(run(),), daemon=True)
        self.thread.start()
        ready.wait(10)


def test_a_server_that_dies_is_a_clear_error(capsys) -> None:
    dying = _DyingServer()
    url = f"ws://127.0.0.1:{dying.port}/ws/capture"
    assert main(["replay", STREAM, "--url", url, "--code", "123456", "--lockstep"]) == 1
    err = capsys.readouterr().err
    assert "the server closed the connection" in err and "Traceback" not in err, err


def test_join_codes_are_blanked_in_the_access_log() -> None:
    make_server(FastAPI(), Settings(), "127.0.0.1", 0)
    logger = logging.getLogger("uvicorn.access")
    record = logger.makeRecord(
        "uvicorn.access",
        logging.INFO,
        __file__,
        1,
        '%s - "%s %s HTTP/%s" %d',
        ("10.0.0.7:5123", "GET", "/join?code=482913&x=1", "1.1", 307),
        None,
    )
    assert all(f.filter(record) for f in logger.filters)
    line = record.getMessage()
    assert "482913" not in line and "/join?code=…&x=1" in line


def test_lockstep_stays_under_the_servers_message_rate(monkeypatch) -> None:
    """A server that acks at once still gets lockstep frames at no more than
    LOCKSTEP_MAX_PER_S: above its own rate limit (100 a second by default) it closes the socket
    (4008), which cut a seeded e2e replay off after 269 frames once the estimator got faster."""
    monkeypatch.setattr(phone_client, "LOCKSTEP_MAX_PER_S", 40.0)
    received: list[float] = []
    loop = asyncio.new_event_loop()
    ready = threading.Event()
    port: list[int] = []

    async def phone(ws) -> None:
        await ws.recv()
        await ws.send(json.dumps({"type": "welcome", "v": 1}))
        async for raw in ws:
            msg = json.loads(raw)
            received.append(time.perf_counter())
            await ws.send(json.dumps({"type": "ack", "ref": msg.get("id"), "dropped": []}))

    async def run() -> None:
        async with serve(phone, "127.0.0.1", 0) as server:
            port.append(server.sockets[0].getsockname()[1])
            ready.set()
            await asyncio.Future()

    threading.Thread(target=loop.run_until_complete, args=(run(),), daemon=True).start()
    ready.wait(10)
    url = f"ws://127.0.0.1:{port[0]}/ws/capture"
    report = asyncio.run(phone_client.replay(STREAM, url, "123456", lockstep=True, leave=False))
    assert report.sent == report.acked > 40
    frames = received[: report.sent]
    # frame i is sent no earlier than i / rate after the first: the rate is a floor on the
    # spacing, which a slow machine can only widen
    assert all(t - frames[0] >= i / 40.0 - 1e-3 for i, t in enumerate(frames))
