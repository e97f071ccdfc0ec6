"""The pieces of the /ws/* abuse limits on their own: the phone clock without jumps, the Origin
rule, the per-address socket caps, the message rate, the join-code tries reserved before the
look-up, and a supervised room."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from server.games.room import RoomOutput
from server.realtime.admission import AddressCaps, MessageRate, origin_refusal
from server.realtime.join_guard import JoinGuard
from server.realtime.phone_clock import JUMP_S, PhoneClock
from server.realtime.room_guard import GuardedRoom
from server.settings import Settings


def test_phone_clock_keeps_plausible_steps_and_removes_jumps() -> None:
    clock = PhoneClock()
    assert clock.session_time(5.0, 100.0) == 5.0
    assert clock.session_time(5.033, 100.033) == pytest.approx(5.033)
    # a replay four times faster than real time keeps its own timestamps
    assert clock.session_time(5.2, 100.075) == pytest.approx(5.2)
    # forward by years: the session's clock goes on at the server's pace
    assert clock.session_time(1e12, 100.108) == pytest.approx(5.2 + 0.033)
    # and the phone's clock from there on counts again, step by step
    assert clock.session_time(1e12 + 0.033, 100.141) == pytest.approx(5.2 + 0.066, abs=1e-3)
    # backwards: no negative step
    now = clock.session_time(3.0, 100.174)
    assert now == pytest.approx(5.2 + 0.099, abs=1e-3)
    # a long silence really was long on the server too
    assert clock.session_time(3.0 + 60, 160.174) == pytest.approx(now + 60)
    # a step may run ahead of the server by up to JUMP_S (a fast replay), not more
    assert clock.session_time(3.0 + 60 + 9, 160.2) == pytest.approx(now + 69)
    assert clock.session_time(3.0 + 60 + 9 + 30, 160.3) == pytest.approx(now + 69 + 0.1)
    first = PhoneClock()
    assert first.session_time(1e15, 0.0) == 0.0  # beyond double precision for frame steps
    with pytest.raises(ValueError):
        first.session_time(math.nan, 0.1)
    assert JUMP_S == 10.0


def _ws(origin: str | None, host: str = "192.168.1.5:8000", scheme: str = "wss"):
    headers = {"host": host} | ({"origin": origin} if origin is not None else {})
    return SimpleNamespace(headers=headers, url=SimpleNamespace(scheme=scheme))


@pytest.mark.parametrize(
    ("origin", "ok"),
    [
        (None, True),  # Godot, taiso replay: no browser
        ("https://192.168.1.5:8000", True),  # the page this server served
        ("https://192.168.1.5:8000/", True),
        ("https://192.168.1.5", False),  # another port is another origin
        ("https://evil.example", False),
        ("null", False),  # sandboxed frames, file:// pages
        ("https://taiso.example.org", True),  # configured
        ("https://192.168.1.5:notaport", False),
    ],
)
def test_origin_rule(origin: str | None, ok: bool) -> None:
    refusal = origin_refusal(_ws(origin), ("https://taiso.example.org",))
    assert (refusal is None) == ok, refusal


def test_default_ports_are_the_same_origin() -> None:
    assert origin_refusal(_ws("https://centre.local", host="centre.local"), ()) is None
    assert origin_refusal(_ws("http://centre.local", host="centre.local:80", scheme="ws"), ()) is None


def test_address_caps_count_pending_and_all_sockets() -> None:
    caps = AddressCaps(Settings(ws_pending_per_address=2, ws_per_address=3))
    assert caps.admit("a") is None and caps.admit("a") is None
    assert "not joined" in caps.admit("a")
    assert caps.admit("b") is None  # another address has its own
    caps.joined("a")
    assert caps.admit("a") is None
    assert "sockets open" in caps.admit("a")
    caps.closed("a", joined=True)
    caps.closed("a", joined=False)
    caps.closed("a", joined=False)
    caps.closed("b", joined=False)
    assert not caps.pending and not caps.total


def test_message_rate_allows_bursts_then_refuses() -> None:
    rate = MessageRate(10.0)
    allowed = sum(rate.allow() for _ in range(100))
    assert 20 <= allowed <= 21  # the burst (two seconds' worth), plus what refilled meanwhile


def test_join_tries_are_reserved_before_the_look_up() -> None:
    guard = JoinGuard(3)
    assert [guard.reserve("a") for _ in range(5)] == [True, True, True, False, False]
    guard.release("a")  # a right code: the try is given back
    guard.release("a")
    guard.failed("a")
    guard.release("a")
    guard.failed("a")
    assert guard.reserve("a") is True  # two refused, one left
    assert guard.reserve("a") is False


class _Room:
    game = "exercise"

    def __init__(self) -> None:
        self.out = RoomOutput(events=[("player_joined", 0, {})])

    def on_pose(self, pose, now) -> None:
        raise RuntimeError("boom")

    def state(self, now):
        return ["p"], {"t": now}

    def drain(self) -> RoomOutput:
        out, self.out = self.out, RoomOutput()
        return out

    def dispose(self, now) -> None:
        raise RuntimeError("again")

    def pause(self, now) -> str:
        return "paused"


def test_guarded_room_reports_its_first_fault_once_and_stops_driving_the_room() -> None:
    faults = []
    room = GuardedRoom(_Room(), 7, lambda: faults.append(1))
    assert room.state(1.0) == (["p"], {"t": 1.0})
    assert room.pause(1.0) == "paused"
    room.on_pose(None, 2.0)
    assert faults == [1] and room.failed
    assert room.state(3.0) == (["p"], {"t": 1.0})  # the last state, the room is not asked again
    assert room.drain().events == [("player_joined", 0, {})]  # what it finished is still taken
    room.dispose(4.0)  # fails again: logged, not raised, not reported twice
    assert faults == [1]
    with pytest.raises(AttributeError):
        room.resume  # noqa: B018 - a game without that action has no such attribute
