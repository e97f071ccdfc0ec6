"""Every bad input of the capture and display sockets: its documented error (and close code where
the handshake cannot go on), nothing changed in the database, the session going on."""

from __future__ import annotations

import json
import math
import struct

import cv2
import numpy as np
import pytest
from sqlalchemy import func, select, update

from integration.serverkit import (
    CAMERA,
    Deployment,
    close_code,
    join,
    keypoints_message,
    recv,
    recv_until,
    send,
    synthetic_stream,
    ws_connect,
)
from server.db.engine import make_engine, session_factory
from server.db.models import (
    ExerciseResult,
    GameSession,
    Participant,
    SessionPlayer,
    SessionSummary,
    utcnow,
)
from server.protocol.errors import CloseCode
from server.protocol.messages import FrameHeader, encode_frame
from server.realtime.estimation_link import FrameDetectors

TABLES = (ExerciseResult, GameSession, Participant, SessionPlayer, SessionSummary)


@pytest.fixture(scope="module")
def game(deployment: Deployment) -> dict:
    person = deployment.ada.participant("Bad input player")
    other = deployment.ada.participant("Second player")
    return deployment.ada.session([person["id"], other["id"]])


@pytest.fixture(scope="module")
def frames() -> list:
    return synthetic_stream()[1]


def _db_state(dep: Deployment) -> dict:
    with session_factory(make_engine(dep.database_url))() as db:
        return {m.__tablename__: db.scalar(select(func.count()).select_from(m)) for m in TABLES}


def _code(game: dict, slot: int = 0) -> str:
    return game["players"][slot]["join_code"]


def _assert_goes_on(ws, frame) -> None:
    """A good keypoints message after the bad one is still acknowledged and estimated."""
    send(ws, keypoints_message(frame))
    ack = recv_until(ws, "ack")
    assert ack["frame"] == frame.frame
    assert recv_until(ws, "feedback")["frame"] == frame.frame


def _error(ws, code: str) -> dict:
    msg = recv_until(ws, "error")
    assert msg["code"] == code, msg
    assert msg["message"] and msg["message"][-1] in ".!?"
    return msg


def test_malformed_json_unknown_type_and_bad_fields_keep_the_connection(
    deployment: Deployment, game: dict, frames: list
) -> None:
    before = _db_state(deployment)
    ws, welcome = join(deployment.server, _code(game))
    assert welcome["type"] == "welcome"
    send(ws, "{not json")
    _error(ws, "bad_json")
    send(ws, {"type": "teleport", "v": 1, "id": "m2"})
    assert _error(ws, "unknown_type")["ref"] == "m2"
    send(ws, {"type": "keypoints", "v": 1, "id": "m3", "camera": "front", "t": 0.0})
    assert _error(ws, "bad_message")["detail"].startswith("keypoints.frame")
    send(ws, {"type": "keypoints", "v": 2, "id": "m4", "camera": "front", "t": 0, "frame": 0})
    assert _error(ws, "protocol_version")["fatal"] is False
    send(ws, json.dumps([1, 2, 3]))
    _error(ws, "bad_message")
    send(ws, {**keypoints_message(frames[0]), "camera": "back"})
    _error(ws, "camera_mismatch")
    send(ws, {**keypoints_message(frames[0]), "people": [{"keypoints": [[1, 2, 0.9]] * 5}]})
    assert "expected 17 keypoints" in _error(ws, "keypoints_shape")["detail"]
    send(ws, {**keypoints_message(frames[0]), "t": "soon"})
    _error(ws, "bad_message")
    send(ws, '{"type": "keypoints", "v": 1, "camera": "front", "t": NaN, "frame": 1}')
    _error(ws, "timestamp_not_finite")
    send(ws, {"type": "join", "v": 1, "code": _code(game), "camera": CAMERA})
    _error(ws, "already_joined")
    _assert_goes_on(ws, frames[0])
    ws.close()
    assert _db_state(deployment) == before


def test_nan_keypoints_are_masked_and_reported(deployment: Deployment, game: dict, frames: list) -> None:
    before = _db_state(deployment)
    ws, _ = join(deployment.server, _code(game), camera={**CAMERA, "id": "nan-cam"})
    line = frames[1].model_copy(update={"camera": "nan-cam"})
    msg = keypoints_message(line)
    msg["people"][0]["keypoints"][9] = [math.nan, math.nan, 0.9]
    send(ws, json.dumps(msg))  # json.dumps writes NaN literals, as a careless client would
    err = _error(ws, "keypoints_not_finite")
    assert err["fatal"] is False and err["detail"].startswith("2 values")
    assert recv_until(ws, "feedback")["status"] in ("calibrating", "tracking", "no_person")
    ws.close()
    assert _db_state(deployment) == before


def test_oversized_and_broken_frames(deployment: Deployment, game: dict, frames: list) -> None:
    before = _db_state(deployment)
    ws, welcome = join(deployment.server, _code(game), camera={**CAMERA, "id": "pic"})
    assert welcome["max_frame_bytes"] == 2 * 1024 * 1024
    header = FrameHeader(type="frame", v=1, id="big", camera="pic", t=0.0, frame=0)
    # One byte above the picture limit (still under the transport's, which has room for the header)
    send(ws, encode_frame(header, b"\xff\xd8\xff" + bytes(2 * 1024 * 1024 - 2)))
    assert "limit 2097152" in _error(ws, "frame_too_large")["detail"]
    png = b"\x89PNG\r\n\x1a\n" + bytes(99)
    send(ws, encode_frame(header.model_copy(update={"id": "png"}), png))
    assert _error(ws, "frame_not_jpeg")["ref"] == "png"
    send(ws, struct.pack(">I", 10_000) + b"{}")
    _error(ws, "frame_header")
    send(ws, b"\x00")
    _error(ws, "frame_header")
    ok, jpeg = cv2.imencode(".jpg", np.full((48, 64, 3), 128, np.uint8))
    assert ok
    send(ws, encode_frame(header.model_copy(update={"id": "real"}), jpeg.tobytes()))
    if FrameDetectors().available:
        assert recv_until(ws, "ack")["ref"] == "real"
        assert recv_until(ws, "feedback")["status"] == "no_person"  # a grey picture
        broken = jpeg.tobytes()[:40]  # a JPEG cut short: starts right, cannot be decoded
        send(ws, encode_frame(header.model_copy(update={"id": "cut", "frame": 1}), broken))
        assert _error(ws, "frame_unreadable")["ref"] == "cut"
    else:
        assert "Error" in _error(ws, "detector_unavailable")["detail"]
    _assert_goes_on(ws, frames[2].model_copy(update={"camera": "pic"}))
    ws.close()
    assert _db_state(deployment) == before


def test_messages_above_the_transport_limit_close_with_1009(deployment: Deployment, game: dict) -> None:
    ws, _ = join(deployment.server, _code(game), camera={**CAMERA, "id": "huge"})
    # Only the frame header, announcing one byte more than the limit: the server refuses it from
    # the header alone. (Streaming 32 MiB instead races the close frame against a TCP reset.)
    length = deployment.server.settings.ws_max_bytes + 1
    ws.socket.sendall(bytes([0x82, 0x80 | 127]) + struct.pack(">Q", length) + b"\x00" * 4)
    assert close_code(ws) == CloseCode.TOO_BIG


def test_handshake_violations_close_with_documented_codes(deployment: Deployment, game: dict) -> None:
    before = _db_state(deployment)
    cases = [
        ({"type": "ping", "v": 1}, "not_joined", CloseCode.NOT_JOINED),
        ("garbage", "bad_json", CloseCode.NOT_JOINED),
        (
            {"type": "join", "v": 7, "code": _code(game), "camera": CAMERA},
            "protocol_version",
            CloseCode.PROTOCOL_VERSION,
        ),
        ({"type": "join", "v": 1, "code": "12ab56", "camera": CAMERA}, "bad_message", CloseCode.NOT_JOINED),
        (
            {"type": "join", "v": 1, "code": _code(game), "camera": CAMERA, "player": 1},
            "wrong_player",
            CloseCode.AUTH_FAILED,
        ),
    ]
    for first, code, close in cases:
        ws = ws_connect(deployment.server, "/ws/capture")
        send(ws, first)
        assert recv(ws)["code"] == code
        assert close_code(ws) == close
    assert _db_state(deployment) == before


def test_unknown_and_expired_join_codes(deployment: Deployment, game: dict) -> None:
    used = {p["join_code"] for p in game["players"]}
    unknown = next(c for c in (f"{i:06d}" for i in range(1000)) if c not in used)
    ws, reply = join(deployment.server, unknown)
    assert reply["code"] == "join_code_unknown" and close_code(ws) == CloseCode.AUTH_FAILED
    person = deployment.ada.participant("Expired code")
    expired = deployment.ada.session([person["id"]])
    with session_factory(make_engine(deployment.database_url))() as db:
        db.execute(
            update(SessionPlayer).where(SessionPlayer.session_id == expired["id"]).values(join_code_expires_at=utcnow())
        )
        db.commit()
    before = _db_state(deployment)
    ws, reply = join(deployment.server, expired["players"][0]["join_code"])
    assert reply["code"] == "join_code_expired" and reply["fatal"] is True
    assert close_code(ws) == CloseCode.AUTH_FAILED
    assert _db_state(deployment) == before


def test_second_phone_for_the_same_player_and_camera(deployment: Deployment, game: dict, frames: list) -> None:
    cam = {**CAMERA, "id": "twin"}
    first, welcome = join(deployment.server, _code(game, 1), camera=cam)
    assert welcome["player"] == 1
    second, reply = join(deployment.server, _code(game, 1), camera=cam)
    assert reply["code"] == "slot_taken"
    assert close_code(second) == CloseCode.SLOT_TAKEN
    other_view, welcome2 = join(deployment.server, _code(game, 1), camera={**cam, "id": "side"})
    assert welcome2["type"] == "welcome"  # a second camera for the same player is welcome
    _assert_goes_on(first, frames[0].model_copy(update={"camera": "twin"}))
    for ws in (first, other_view):
        ws.close()


def test_display_token_for_another_session(deployment: Deployment, game: dict) -> None:
    person = deployment.ada.participant("Other session")
    other = deployment.ada.session([person["id"]])
    before = _db_state(deployment)
    ws = ws_connect(deployment.server, "/ws/display")
    send(ws, {"type": "subscribe", "v": 1, "session": game["id"], "token": other["display_token"]})
    assert recv(ws)["code"] == "display_token_invalid"
    assert close_code(ws) == CloseCode.AUTH_FAILED
    good = ws_connect(deployment.server, "/ws/display")
    send(good, {"type": "subscribe", "v": 1, "session": game["id"], "token": game["display_token"]})
    assert recv(good)["type"] == "subscribed"
    send(good, "{oops")
    assert recv_until(good, "error")["code"] == "bad_json"
    assert recv_until(good, "snapshot")["session"] == game["id"]  # the display goes on
    good.close()
    assert _db_state(deployment) == before


def test_an_estimator_that_cannot_be_built_refuses_the_phone_not_the_server(deployment: Deployment, game: dict) -> None:
    def broken(template, seed, camera):
        raise RuntimeError("no estimator here")

    server = deployment.fresh_server(pipeline_factory=broken)
    try:
        ws, reply = join(server, _code(game), camera={**CAMERA, "id": "broken"})
        assert reply["code"] == "estimation_failed" and reply["fatal"] is True
        assert close_code(ws) == CloseCode.INTERNAL_ERROR
        assert deployment.ada.client.get(server.http + "/healthz").status_code == 200
    finally:
        server.stop()


def test_guessing_join_codes_is_slowed_down(deployment: Deployment, game: dict) -> None:
    server = deployment.fresh_server(join_failures_per_minute=3)
    try:
        used = {p["join_code"] for p in game["players"]}
        guesses = [c for c in (f"{i:06d}" for i in range(100)) if c not in used][:3]
        for guess in guesses:
            ws, reply = join(server, guess)
            assert reply["code"] == "join_code_unknown" and close_code(ws) == CloseCode.AUTH_FAILED
        ws, reply = join(server, _code(game), camera={**CAMERA, "id": "after-guesses"})
        assert reply["code"] == "too_many_attempts"  # even the right code waits a minute
        assert close_code(ws) == CloseCode.TOO_MANY_ATTEMPTS
    finally:
        server.stop()
