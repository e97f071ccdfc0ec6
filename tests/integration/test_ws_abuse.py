"""The attacks of issue 17 on /ws/* as regression tests, with real sockets on loopback: parallel
join-code guesses, foreign origins, big and hostile messages, idle sockets, floods, a phone's
clock jump, and a room that fails. Each bounded in count; none asserts a wall-clock time."""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import struct
import time
from collections.abc import Iterator

import pytest
import websockets
from websockets.asyncio.client import connect as aconnect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from integration.serverkit import (
    CAMERA,
    Deployment,
    DisplayRecorder,
    LiveServer,
    close_code,
    join,
    keypoints_message,
    recv,
    recv_until,
    send,
    stored_results,
    synthetic_stream,
    ws_connect,
)
from server.db import sessions as sessions_db
from server.db.engine import make_engine, session_factory
from server.db.models import GameSession
from server.estimation.templates import load_template
from server.games.exercise import ExerciseRoom
from server.protocol.errors import CloseCode
from server.realtime.phone_clock import JUMP_S


@pytest.fixture(scope="module")
def frames() -> list:
    return synthetic_stream()[1]


@contextlib.contextmanager
def server_with(dep: Deployment, **overrides: object) -> Iterator[LiveServer]:
    server = dep.fresh_server(**overrides)
    try:
        yield server
    finally:
        server.stop()


@contextlib.contextmanager
def counted_look_ups(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """Every join code the server looks up in the database (the server runs in this process)."""
    seen: list[str] = []
    real = sessions_db.find_join_code

    def counting(db, code):
        seen.append(code)
        return real(db, code)

    monkeypatch.setattr(sessions_db, "find_join_code", counting)
    yield seen


def _wrong_codes(game: dict, n: int) -> list[str]:
    used = {p["join_code"] for p in game["players"]}
    return [c for c in (f"{i:06d}" for i in range(n + len(used))) if c not in used][:n]


async def _guess(url: str, code: str) -> str:
    """One guess on its own socket: how it ended ("http 429", "close 4029", ...)."""
    try:
        async with aconnect(url, open_timeout=60, close_timeout=5) as ws:
            await ws.send(json.dumps({"type": "join", "v": 1, "code": code, "camera": CAMERA}))
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), 60)
            except ConnectionClosed as exc:
                return f"close {exc.rcvd.code if exc.rcvd else None}"
    except InvalidStatus as exc:
        return f"http {exc.response.status_code}"
    except (TimeoutError, OSError) as exc:
        return f"network {type(exc).__name__}"


def _masked(opcode: int, payload: bytes) -> bytes:
    """A client frame (payload < 126 bytes), masked with a zero key, which leaves it as is."""
    return bytes([0x80 | opcode, 0x80 | len(payload)]) + b"\x00" * 4 + payload


async def _raw_guess(port: int, code: str) -> str:
    """`_guess` on a bare socket: a fraction of a WebSocket client's work, so that 3,000 of them
    stay quick."""
    join_text = json.dumps({"type": "join", "v": 1, "code": code, "camera": CAMERA}).encode()
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        writer.write(
            f"GET /ws/capture HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
            "Sec-WebSocket-Version: 13\r\n\r\n".encode()
        )
        status = int((await reader.readuntil(b"\r\n\r\n")).split()[1])
        if status != 101:
            return f"http {status}"
        writer.write(_masked(1, join_text))
        while True:
            head = await reader.readexactly(2)
            size = head[1] & 0x7F
            if size >= 126:
                size = int.from_bytes(await reader.readexactly(2 if size == 126 else 8), "big")
            payload = await reader.readexactly(size)
            if head[0] & 0x0F == 8:
                writer.write(_masked(8, payload[:2]))
                return f"close {int.from_bytes(payload[:2], 'big')}"
    except (OSError, asyncio.IncompleteReadError) as exc:
        return f"network {type(exc).__name__}"
    finally:
        writer.close()


async def _guess_all(url: str, codes: list[str], raw_port: int | None = None) -> dict[str, int]:
    """All guesses at once, at most 500 sockets opening at a time (more overflow the listening
    socket's backlog, and the kernel's retries of the dropped connections take seconds)."""
    opening = asyncio.Semaphore(500)

    async def guess(code: str) -> str:
        async with opening:
            return await (_raw_guess(raw_port, code) if raw_port else _guess(url, code))

    outcomes: dict[str, int] = {}
    for outcome in await asyncio.gather(*(guess(c) for c in codes)):
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    return outcomes


def test_parallel_guesses_are_counted_before_the_look_up(
    deployment: Deployment, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The limiter alone (no socket caps): 400 guesses at once, at most 20 looked up."""
    game = deployment.ada.session([deployment.ada.participant("Guessed")["id"]])
    with (
        server_with(deployment, ws_pending_per_address=10_000, ws_per_address=10_000) as server,
        counted_look_ups(monkeypatch) as looked_up,
    ):
        outcomes = asyncio.run(_guess_all(server.ws + "/ws/capture", _wrong_codes(game, 400)))
    assert len(looked_up) <= 20, (len(looked_up), outcomes)
    assert set(outcomes) <= {"close 4003", "close 4029"}, outcomes
    assert outcomes.get("close 4003", 0) == len(looked_up)


def test_three_thousand_parallel_guesses_at_the_default_limits(
    deployment: Deployment, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The attack as reported: 3,000 guesses at once from one address; a phone on another
    address joins meanwhile."""
    game = deployment.ada.session([deployment.ada.participant("Guessed 3000")["id"]])
    with server_with(deployment) as server, counted_look_ups(monkeypatch) as looked_up:
        outcomes = asyncio.run(_guess_all(server.ws + "/ws/capture", _wrong_codes(game, 3000), raw_port=server.port))
        guesses_looked_up = len(looked_up)

        async def legit() -> dict:
            async with aconnect(server.ws + "/ws/capture", local_addr=("127.0.0.2", 0)) as ws:
                await ws.send(
                    json.dumps({"type": "join", "v": 1, "camera": CAMERA, "code": game["players"][0]["join_code"]})
                )
                return json.loads(await ws.recv())

        welcome = asyncio.run(legit())
    assert guesses_looked_up <= 20, (guesses_looked_up, outcomes)
    assert set(outcomes) <= {"close 4003", "close 4029", "http 429"}, outcomes
    assert sum(outcomes.values()) == 3000
    assert welcome["type"] == "welcome", welcome


def test_origin_of_another_site_is_refused(deployment: Deployment) -> None:
    server = deployment.server
    url = server.ws + "/ws/display"
    with pytest.raises(InvalidStatus) as refused:
        websockets.sync.client.connect(url, origin="https://evil.example", open_timeout=10)
    assert refused.value.response.status_code == 403
    for origin in (f"http://127.0.0.1:{server.port}", None):
        # same origin (the Host header the page came to) and no Origin (Godot, taiso replay)
        ws = websockets.sync.client.connect(url, origin=origin, open_timeout=10, legacy=True)
        send(ws, {"type": "ping", "v": 1})
        assert recv(ws)["code"] == "not_joined"
        ws.close()
    with server_with(deployment, allowed_origins=("https://taiso.example.org",)) as other:
        ws = websockets.sync.client.connect(
            other.ws + "/ws/capture", legacy=True, origin="https://taiso.example.org", open_timeout=10
        )
        send(ws, {"type": "ping", "v": 1})
        assert recv(ws)["code"] == "not_joined"
        ws.close()


def test_a_big_message_before_joining_is_refused_unread(
    deployment: Deployment, monkeypatch: pytest.MonkeyPatch
) -> None:
    import server.realtime.capture as capture

    parsed: list[int] = []
    real = capture.parse_capture
    monkeypatch.setattr(capture, "parse_capture", lambda raw: (parsed.append(len(raw)), real(raw))[1])
    # A 10 MB text message sent whole: the server closes after its frame header.
    ws = ws_connect(deployment.server, "/ws/capture")
    with contextlib.suppress(ConnectionClosed, OSError):
        ws.send('{"type": "join", "pad": "' + "x" * 10_000_000 + '"}')
    ws.close()
    # Announced only, 10 kB: one byte of payload is not even needed to refuse it.
    ws = ws_connect(deployment.server, "/ws/capture")
    ws.socket.sendall(bytes([0x81, 0x80 | 126]) + struct.pack(">H", 10_000) + b"\x00" * 4)
    assert close_code(ws) == CloseCode.TOO_BIG
    assert all(n <= 8 * 1024 for n in parsed), parsed


def test_after_joining_text_has_a_limit_and_pictures_theirs(deployment: Deployment, frames: list) -> None:
    game = deployment.ada.session([deployment.ada.participant("Big texts")["id"]])
    ws, welcome = join(deployment.server, game["players"][0]["join_code"])
    assert welcome["type"] == "welcome"
    send(ws, {**keypoints_message(frames[0]), "id": "big", "pad": "x" * 300_000})
    err = recv_until(ws, "error")
    assert err["code"] == "message_too_large" and not err["fatal"], err
    send(ws, keypoints_message(frames[0]))
    assert recv_until(ws, "ack")["frame"] == frames[0].frame
    ws.close()


def test_idle_sockets_time_out_and_are_capped_per_address(deployment: Deployment) -> None:
    with server_with(deployment, join_timeout_s=1.0, ws_pending_per_address=4, ws_per_address=6) as server:
        idle = [ws_connect(server, "/ws/capture") for _ in range(4)]
        with pytest.raises(InvalidStatus) as refused:
            ws_connect(server, "/ws/display")
        assert refused.value.response.status_code == 429
        for ws in idle:  # no join within the timeout: closed, and their places free again
            assert recv(ws)["code"] == "join_timeout"
            assert close_code(ws) == CloseCode.NOT_JOINED
        game = deployment.ada.session([deployment.ada.participant("Capped")["id"]])
        code = game["players"][0]["join_code"]
        joined = [join(server, code, camera={**CAMERA, "id": f"cam{i}"}) for i in range(6)]
        assert all(w["type"] == "welcome" for _, w in joined)
        with pytest.raises(InvalidStatus):  # six open sockets from this address in all
            ws_connect(server, "/ws/capture")
        for ws, _ in joined:
            ws.close()


def test_a_message_flood_is_closed_with_4008(deployment: Deployment) -> None:
    with server_with(deployment, ws_messages_per_s=20.0) as server:
        game = deployment.ada.session([deployment.ada.participant("Flooder")["id"]])
        display = DisplayRecorder(server, game)
        ws, _ = join(server, game["players"][0]["join_code"])
        with contextlib.suppress(ConnectionClosed):
            for i in range(500):
                send(ws, {"type": "ping", "v": 1, "id": f"p{i}"})
        codes = []
        with contextlib.suppress(ConnectionClosed):
            while True:
                msg = recv(ws)
                codes.append(msg.get("code"))
        assert "too_many_messages" in codes
        assert ws.protocol.close_rcvd.code == CloseCode.TOO_MANY_MESSAGES
        n = len(display.snapshots)
        display.wait_snapshot(lambda s: s["seq"] > n + 3)  # the session goes on
        display.close()


def test_hostile_json_is_bad_json_before_and_after_joining(deployment: Deployment, frames: list) -> None:
    nested = "[" * 5000 + "]" * 5000
    huge = '{"type": "join", "v": 1, "code": "123456", "player": 1' + "0" * 5000 + "}"
    for raw in (nested, huge):
        ws = ws_connect(deployment.server, "/ws/capture")
        send(ws, raw[:8000])
        assert recv(ws)["code"] == "bad_json"
        assert close_code(ws) == CloseCode.NOT_JOINED
    game = deployment.ada.session([deployment.ada.participant("Hostile JSON")["id"]])
    display = DisplayRecorder(deployment.server, game)
    ws, _ = join(deployment.server, game["players"][0]["join_code"])
    send(ws, "[" * 50_000 + "]" * 50_000)
    assert recv_until(ws, "error")["code"] == "bad_json"
    send(ws, '{"type": "keypoints", "v": 1, "camera": "front", "t": 0, "frame": 1' + "0" * 5000 + "}")
    assert recv_until(ws, "error")["code"] == "bad_json"
    big_frame = keypoints_message(frames[0].model_copy(update={"frame": 10**3999}))
    send(ws, big_frame)
    assert recv_until(ws, "error")["code"] == "bad_message"
    send(ws, keypoints_message(frames[1]))
    assert recv_until(ws, "ack")["frame"] == frames[1].frame
    display.wait_snapshot(lambda s: s["players"] and s["players"][0]["last_frame"])
    assert all(
        len(str(p["last_frame"]["frame"])) < 20 for s in display.snapshots for p in s["players"] if p["last_frame"]
    )
    ws.close()
    display.close()


def _play(ws, frames: list) -> list[dict]:
    """Lockstep (each frame after the previous one's ack); every message received, until the
    stream ends or the server closes."""
    got: list[dict] = []
    with contextlib.suppress(ConnectionClosed):
        for line in frames:
            send(ws, keypoints_message(line))
            while (msg := recv(ws))["type"] != "ack":
                got.append(msg)
            got.append(msg)
    return got


def test_a_phone_clock_jump_is_not_a_duration(deployment: Deployment, frames: list) -> None:
    game = deployment.ada.session([deployment.ada.participant("Clock jump")["id"]])
    ws, _ = join(deployment.server, game["players"][0]["join_code"])
    jumped = [f if i < len(frames) // 2 else f.model_copy(update={"t": f.t + 1e12}) for i, f in enumerate(frames)]
    _play(ws, jumped)
    ws.close()
    rows = stored_results(deployment, game["id"], at_least=1)
    assert rows, "no repetition stored"
    limit = load_template("pose1").duration + JUMP_S
    assert all(0 <= r.duration_s <= limit for r in rows), [r.duration_s for r in rows]


class _BrokenRoom(ExerciseRoom):
    """An exercise room that fails in `state` once its first repetition is scored."""

    def state(self, now: float):
        if any(p.exercises_done for p in self._players.values()):
            raise RuntimeError("injected room fault")
        return super().state(now)


def test_a_failing_room_ends_its_game_cleanly_and_no_other(
    deployment: Deployment, frames: list, caplog: pytest.LogCaptureFixture
) -> None:
    server = deployment.server
    hub = server.app.state.hub
    broken = deployment.ada.session([deployment.ada.participant("Broken room")["id"]])
    healthy = deployment.ada.session([deployment.ada.participant("Healthy room")["id"]])
    default = hub.games["exercise"]
    hub.games = {
        **hub.games,
        "exercise": lambda live: (
            _BrokenRoom(live.id, load_template(live.template)) if live.id == broken["id"] else default(live)
        ),
    }
    try:
        display_b, display_h = DisplayRecorder(server, broken), DisplayRecorder(server, healthy)
        ws_h, _ = join(server, healthy["players"][0]["join_code"])
        ws_b, _ = join(server, broken["players"][0]["join_code"])
        with caplog.at_level(logging.ERROR):
            got = _play(ws_b, frames + frames)
            with contextlib.suppress(ConnectionClosed, TimeoutError):
                while True:
                    got.append(recv(ws_b))
            errors = [m for m in got if m["type"] == "error"]
            assert [e["code"] for e in errors] == ["game_failed"] and errors[0]["fatal"], errors
            assert ws_b.protocol.close_rcvd.code == CloseCode.SESSION_ENDED
        ended = display_b.wait_for(lambda e: e["kind"] == "session_ended")
        assert ended["data"] == {"reason": "game_failed"}
        deadline = time.monotonic() + 10
        while display_b.close_code is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert display_b.close_code == CloseCode.SESSION_ENDED
        assert any(m.get("code") == "game_failed" for m in display_b.messages)
        assert any(f"session {broken['id']}" in r.getMessage() and r.exc_info for r in caplog.records), [
            r.getMessage() for r in caplog.records
        ]
        assert len(stored_results(deployment, broken["id"], at_least=1)) == 1  # the repetition before
        engine, status = make_engine(deployment.database_url), None
        deadline = time.monotonic() + 10
        while status != "ended" and time.monotonic() < deadline:  # the close's last step
            with session_factory(engine)() as db:
                status = db.get(GameSession, broken["id"]).status
            time.sleep(0.05)
        engine.dispose()
        assert status == "ended"
        # The other session goes on: its phone is estimated, its display gets snapshots.
        _play(ws_h, frames[:5])
        n = len(display_h.snapshots)
        display_h.wait_snapshot(lambda s: s["seq"] > display_h.snapshots[n - 1]["seq"] + 3)
        ws_h.close()
        display_h.close()
        display_b.close()
    finally:
        hub.games = {**hub.games, "exercise": default}


def test_a_connection_that_sends_nothing_is_closed(deployment: Deployment) -> None:
    """Raw TCP connections that never send a request are closed after the keep-alive timeout
    (they used to be kept for ever, and a thousand of them exhausted the file descriptors)."""

    async def idle_then_request(port: int) -> tuple[list[bytes], bytes]:
        idle = [await asyncio.open_connection("127.0.0.1", port) for _ in range(20)]
        # the server closes them: read returns end-of-file (bounded wait: this is no timing test)
        ends = await asyncio.wait_for(asyncio.gather(*(r.read(100) for r, _ in idle)), 60)
        for _, w in idle:
            w.close()
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        writer.write(f"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
        status = await reader.readline()
        writer.close()
        return ends, status

    with server_with(deployment) as server:
        ends, status = asyncio.run(idle_then_request(server.port))
    assert ends == [b""] * 20
    assert status.startswith(b"HTTP/1.1 200")
