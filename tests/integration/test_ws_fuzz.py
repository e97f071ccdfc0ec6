"""A seeded WebSocket fuzzer over the protocol's message types (issue 17): mutated joins,
keypoints, pictures, pings, recalibrations and subscribes, before and after joining.

Every case must end as the protocol says: before joining, a documented error and close code
(or a welcome); after joining, an answer and the connection still open. A server error
(`estimation_failed`, 1011, a dropped connection, an ERROR in the server's log) fails the test,
and the session's display must go on getting snapshots with sane numbers. The cases are fixed
by the seed and bounded in number."""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import random
import struct

import pytest
from websockets.exceptions import ConnectionClosed

from integration.serverkit import (
    CAMERA,
    Deployment,
    DisplayRecorder,
    join,
    keypoints_message,
    recv,
    send,
    synthetic_stream,
    ws_connect,
)
from server.protocol.messages import FrameHeader, encode_frame
from server.protocol.stream import MAX_INT

SEED = 17
PRE_JOIN_CASES = 60
JOINED_CASES = 300
HANDSHAKE_CLOSES = {1009, 4000, 4001, 4003, 4009, 4011, 4029}
HOSTILE = [
    None,
    True,
    -1,
    0,
    1.5,
    -1e308,
    1e308,
    2**53,
    2**63,
    10**4000,
    "",
    "x" * 5000,
    "日本語",
    [],
    {},
    [[[[]]]],
    {"a": {"b": {"c": None}}},
    [1] * 200,
    float("nan"),
]
RAW_HOSTILE = [
    "",
    "{",
    "null",
    "[]",
    '"text"',
    "[" * 3000 + "]" * 3000,
    '{"type": "keypoints", "v": 1, "frame": 1' + "0" * 5000 + "}",
    '{"type": "join", "v": 1e999}',
    '{"type": "ping", "v": 1, "id": "\\ud800"}',
    "\x00\x01\x02",
]
JPEG = b"\xff\xd8\xff\xe0" + bytes(64)


def _paths(obj, prefix=()):
    """Every place in a JSON value (dict keys and list indices), for mutations to aim at."""
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:4]):
            yield from _paths(v, (*prefix, i))


def _mutate(rng: random.Random, msg: dict) -> str:
    """One mutation of a valid message, as the text sent."""
    msg = copy.deepcopy(msg)
    kind = rng.randrange(6)
    if kind == 0:
        return rng.choice(RAW_HOSTILE)
    paths = [p for p in _paths(msg) if p]
    path = rng.choice(paths)
    parent = msg
    for step in path[:-1]:
        parent = parent[step]
    if kind == 1 and isinstance(parent, dict):
        del parent[path[-1]]
    elif kind == 2 and isinstance(parent, dict):
        parent[rng.choice(["extra", "Type", path[-1]])] = rng.choice(HOSTILE)
    elif kind == 3:
        msg["type"] = rng.choice(["join", "keypoints", "frame", "subscribe", "ping", "nope", 7])
    else:
        parent[path[-1]] = rng.choice(HOSTILE)
    return json.dumps(msg)


def _binary(rng: random.Random, camera: str) -> bytes:
    header = FrameHeader(type="frame", v=1, id="f", camera=camera, t=0.5, frame=1)
    choice = rng.randrange(4)
    if choice == 0:
        return rng.randbytes(rng.randrange(1, 64))
    if choice == 1:
        return struct.pack(">I", rng.choice([0, 5, 4097, 2**32 - 1])) + b"{}"
    if choice == 2:
        head = _mutate(rng, json.loads(header.model_dump_json())).encode()
        return struct.pack(">I", len(head)) + head + JPEG
    return encode_frame(header, rng.choice([JPEG, b"PNG" + bytes(10), b""]))


def _server_errors(records: list[logging.LogRecord]) -> list[str]:
    return [r.getMessage() for r in records if r.levelno >= logging.ERROR and r.name.startswith(("server", "uvicorn"))]


@pytest.fixture(scope="module")
def frames() -> list:
    return synthetic_stream()[1]


def test_fuzzed_messages_get_documented_answers(
    deployment: Deployment, frames: list, caplog: pytest.LogCaptureFixture
) -> None:
    rng = random.Random(SEED)
    game = deployment.ada.session([deployment.ada.participant("Fuzzed")["id"]])
    code = game["players"][0]["join_code"]
    valid_join = {"type": "join", "v": 1, "id": "j", "code": code, "camera": CAMERA}
    valid = [
        valid_join,
        keypoints_message(frames[0]),
        {"type": "ping", "v": 1, "id": "p"},
        {"type": "recalibrate", "v": 1},
        {"type": "leave", "v": 1},
        {"type": "subscribe", "v": 1, "session": game["id"], "token": "t"},
    ]
    # Rate and join-code limits out of the way: the fuzzer checks answers, not the limits.
    server = deployment.fresh_server(ws_messages_per_s=100_000.0, join_failures_per_minute=10_000)
    failures: list[str] = []
    try:
        display = DisplayRecorder(server, game)
        with caplog.at_level(logging.ERROR):
            for i in range(PRE_JOIN_CASES):
                case = _binary(rng, "front") if rng.random() < 0.15 else _mutate(rng, rng.choice(valid))
                ws = ws_connect(server, "/ws/capture")
                with contextlib.suppress(ConnectionClosed):
                    send(ws, case)
                got: list[dict] = []
                with contextlib.suppress(ConnectionClosed, TimeoutError):
                    while True:
                        got.append(recv(ws, timeout=10))
                        if got[-1]["type"] == "welcome":
                            break
                closed = ws.protocol.close_rcvd.code if ws.protocol.close_rcvd else None
                ws.close()
                welcomed = any(m["type"] == "welcome" for m in got)
                codes = [m.get("code") for m in got if m["type"] == "error"]
                if not welcomed and (closed not in HANDSHAKE_CLOSES or "estimation_failed" in codes):
                    failures.append(f"pre-join case {i} {str(case)[:120]!r}: {codes}, close {closed}")
            ws, welcome = join(server, code, camera={**CAMERA, "id": "fuzz"})
            assert welcome["type"] == "welcome", welcome
            joined_valid = [m for m in valid if m["type"] not in ("leave", "subscribe")]
            joined_valid[1] = keypoints_message(frames[0].model_copy(update={"camera": "fuzz"}))
            for i in range(JOINED_CASES):
                case = _binary(rng, "fuzz") if rng.random() < 0.15 else _mutate(rng, rng.choice(joined_valid))
                try:
                    send(ws, case)
                    send(ws, {"type": "ping", "v": 1, "id": f"probe{i}"})
                    while (msg := recv(ws))["type"] != "pong" or msg["ref"] != f"probe{i}":
                        if msg["type"] == "error" and (msg["fatal"] or msg["code"] == "estimation_failed"):
                            failures.append(f"joined case {i} {str(case)[:120]!r}: {msg}")
                except (ConnectionClosed, TimeoutError) as exc:
                    failures.append(f"joined case {i} {str(case)[:120]!r} dropped the phone: {exc!r}")
                    ws, _ = join(server, code, camera={**CAMERA, "id": f"fuzz{i}"})
            ws.close()
            seq = display.snapshots[-1]["seq"]
            display.wait_snapshot(lambda s: s["seq"] > seq + 3)
        failures += [f"server log: {m}" for m in _server_errors(caplog.records)]
        assert display.close_code is None, display.close_code
        frames_seen = [p["last_frame"]["frame"] for s in display.snapshots for p in s["players"] if p.get("last_frame")]
        assert all(0 <= f <= MAX_INT for f in frames_seen)
        display.close()
    finally:
        server.stop()
    assert not failures, "\n".join(failures[:20])
