"""The Godot display under bad input, from a stand-in /ws/display (display_feed.py): garbage and
unknown messages, an event for a player the snapshot does not list, a huge name, a server that
goes away (reconnect with back-off and resume from the last event seq), a newer protocol
version (the "please update" screen), and a refused display token. No crash, a calm message."""

from __future__ import annotations

from pathlib import Path

import pytest

from e2e.display_feed import FeedServer, subscribed
from e2e.godotkit import Display, require_godot

HUGE = "Hana " * 2000


def snapshot(seq: int, players: list, events: list, v: int = 1) -> dict:
    return {
        "type": "snapshot",
        "v": v,
        "session": 1,
        "seq": seq,
        "t": seq / 10,
        "game": "exercise",
        "players": players,
        "game_state": {"template": "pose1"},
        "events": events,
    }


def player(slot: int, name: str, **extra: object) -> dict:
    return {
        "slot": slot,
        "participant": name,
        "connected": True,
        "status": "tracking",
        "calibration_progress": 1.0,
        "pose": "arms_up",
        "pose_confidence": 0.9,
        "angles": [[0.0, 0.0, 2.4, 0.0], [0.0, 0.0, -2.4, 0.0]],
        "score": 10.0,
        "exercises_done": 1,
        "last_frame": {"camera": "front", "frame": 3, "t": 0.1},
        **extra,
    }


def test_bad_messages_and_a_lost_server_leave_a_calm_display(tmp_path: Path) -> None:
    require_godot()
    first = [
        ("send", subscribed("exercise")),
        ("send", snapshot(1, [player(0, HUGE)], [{"seq": 4, "kind": "player_joined", "player": 0, "data": {}}])),
        ("send", "this is not JSON {"),
        ("send", {"type": "hologram", "v": 1}),
        (
            "send",
            snapshot(
                2,
                [player(0, HUGE, angles=[[1, 2], "x"], pose=7)],
                [{"seq": 5, "kind": "exercise_result", "player": 7, "data": {"pose_accuracy": "high"}}],
            ),
        ),
        ("send", snapshot(3, "not a list", [])),
        ("send", snapshot(4, [player(0, HUGE)], [])),
        ("sleep", 2.0),
        ("drop",),  # the server goes away without a close frame
    ]
    second = [
        ("send", subscribed("exercise")),
        ("send", snapshot(5, [player(0, HUGE)], [{"seq": 6, "kind": "pose_changed", "player": 0, "data": {}}])),
        ("sleep", 2.0),
        ("send", snapshot(6, [player(0, HUGE)], [], v=2)),  # a newer server
        ("hold",),
    ]
    server = FeedServer([first, second])
    try:
        display = Display(
            tmp_path, f"--server={server.url}", "--session=1", "--token=t", "--exit-on=msg_update", "--timeout=90"
        )
        status, record = display.wait(timeout_s=120)
    finally:
        server.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"] == ["lobby", "exercise", "msg_update"]
    assert record["connection"] == ["connecting", "live", "reconnecting", "live", "update"]
    assert server.subscribes[1]["last_seq"] == 5  # resumed from the last event it saw
    assert "last_seq" not in server.subscribes[0]
    assert len(record["ignored"]) == 3  # the garbage line, the unknown type, the malformed snapshot
    assert record["unknown_player_events"] == 1
    assert record["players"]["0"] == "Hana Hana Hana Hana Han…"  # 24 characters, trimmed calmly
    for screen in ("exercise", "reconnecting", "msg_update"):
        assert (tmp_path / f"display-{screen}.png").stat().st_size > 10_000
    display.keep_screenshots(only=("reconnecting", "msg_update"))


@pytest.mark.parametrize("close_code, screen", [(4003, "msg_refused"), (4000, "msg_update")])
def test_a_refusing_server_gets_a_calm_explanation(close_code: int, screen: str, tmp_path: Path) -> None:
    require_godot()
    server = FeedServer([[("close", close_code)]])
    try:
        display = Display(
            tmp_path,
            f"--server={server.url}",
            "--session=1",
            "--token=wrong",
            f"--exit-on={screen}",
            "--timeout=60",
            screenshots=False,
        )
        status, record = display.wait(timeout_s=90)
    finally:
        server.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"] == ["lobby", screen] and len(server.subscribes) == 1  # no retrying


def test_a_failed_game_says_so_and_does_not_retry(tmp_path: Path) -> None:
    """`game_failed` then 4011: the "game stopped" message, not the normal end (issue 17)."""
    require_godot()
    server = FeedServer(
        [
            [
                ("send", subscribed("exercise")),
                ("send", snapshot(1, [player(0, "Hana")], [])),
                (
                    "send",
                    {
                        "type": "error",
                        "v": 1,
                        "code": "game_failed",
                        "fatal": True,
                        "message": "The game stopped because of a fault on the server. The results so far are saved.",
                    },
                ),
                ("close", 4011, "game_failed"),  # as the server closes: the reason is the error code
            ]
        ]
    )
    try:
        display = Display(
            tmp_path,
            f"--server={server.url}",
            "--session=1",
            "--token=t",
            "--exit-on=msg_game_failed",
            "--timeout=60",
            screenshots=False,
        )
        status, record = display.wait(timeout_s=90)
    finally:
        server.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["connection"][-1] == "failed" and len(server.subscribes) == 1
    assert record["screens"][-1] == "msg_game_failed"
