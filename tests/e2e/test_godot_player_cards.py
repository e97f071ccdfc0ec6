"""The player card (clients/godot/scenes/player_card.tscn) on the calibration screen, from a
stand-in /ws/display: the live server's runs pass calibration in a moment (tracking needs no
T-pose), so here two players stay in it long enough to be seen, one half way, one done."""

from __future__ import annotations

from pathlib import Path

from e2e.display_feed import FeedServer, subscribed
from e2e.godotkit import Display, require_godot


def calibrating(slot: int, name: str, progress: float) -> dict:
    return {
        "slot": slot,
        "participant": name,
        "connected": True,
        "status": "calibrating",
        "calibration_progress": progress,
        "pose": None,
        "pose_confidence": 0.0,
        "angles": [[0.0, 0.0, 1.2, 0.0], [0.0, 0.0, -1.2, 0.0]] if progress > 0 else None,
        "score": None,
        "exercises_done": 0,
        "last_frame": {"camera": "front", "frame": 3, "t": 0.1},
    }


def test_calibration_cards_show_each_players_progress(tmp_path: Path) -> None:
    require_godot()
    players = [calibrating(0, "Hana", 0.5), calibrating(1, "Kenji", 1.0)]
    snapshot = {
        "type": "snapshot",
        "v": 1,
        "session": 1,
        "seq": 1,
        "t": 0.1,
        "game": "exercise",
        "players": players,
        "game_state": {},
        "events": [],
    }
    server = FeedServer(
        [[("send", subscribed("exercise")), ("send", snapshot), ("sleep", 3.0), ("close", 4011, "session_ended")]]
    )
    try:
        display = Display(
            tmp_path, f"--server={server.url}", "--session=1", "--token=t", "--exit-on=results", "--timeout=60"
        )
        status, record = display.wait(timeout_s=90)
    finally:
        server.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"] == ["lobby", "calibration", "results"]
    assert (tmp_path / "display-calibration.png").stat().st_size > 10_000
    display.keep_screenshots(only=("calibration",))
