"""The Godot display's rhythm-game and whack-a-mole scenes with two players who play well: the
snapshots come from the real game rooms (server/games) driven by simulated players on a simulated
clock, sent by a stand-in /ws/display (display_feed.py) — whack-a-mole needs two coordinated
players, which recorded streams cannot be. These runs also make the game screenshots."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from e2e.display_feed import FeedServer, game_feed, paced, subscribed
from e2e.godotkit import Display, require_godot


@pytest.mark.parametrize("game, lang", [("rhythm", "en"), ("whack_a_mole", "ja")])
def test_the_display_shows_a_game_from_lobby_to_results(game: str, lang: str, tmp_path: Path) -> None:
    require_godot()
    feed = game_feed(game, seconds=90)
    server = FeedServer([[("send", subscribed(game)), *paced(feed, speed=2.0), ("hold",)]])
    try:
        display = Display(
            tmp_path,
            f"--server={server.url}",
            "--session=1",
            "--token=t",
            "--codes=482913,551204",
            "--exit-on=results",
            "--timeout=120",
            f"--lang={lang}",
            f"--shot-delay={game}:4",
        )
        status, record = display.wait(timeout_s=150)
    finally:
        server.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"] == ["lobby", "calibration", "countdown", game, "results"]
    assert record["locale"] == lang and record["font"].endswith(".ttf")  # a font with Japanese glyphs
    assert record["players"] == {"0": "Hana", "1": "Kenji"}
    assert record["beats"] >= 5  # the beat clicked along with the game's clock
    round_points = {}
    for snapshot in feed:
        for event in snapshot["game_state"].get("events", []):
            if event["kind"] == "round_result":
                round_points[str(event["player"])] = event["data"]["points"]
    assert set(round_points) == {"0", "1"} and min(round_points.values()) > 0
    for slot, points in round_points.items():
        assert record["results"][slot]["score"] == pytest.approx(points, abs=0.5)
        assert 0.0 < record["results"][slot]["quality"] <= 1.0  # exercise_result quality, averaged
    for screen in record["screens"]:
        assert (tmp_path / f"display-{screen}.png").stat().st_size > 10_000
    if game == "rhythm":
        check_pose_pictograms(feed, record, tmp_path / "display-rhythm.png")
    # English lobby, calibration and results come from the live server's run (test_godot_display.py).
    display.keep_screenshots(only=("countdown", game)) if lang == "en" else display.keep_screenshots(f"-{lang}")


def check_pose_pictograms(feed: list[dict], record: dict, shot: Path) -> None:
    """Every lane of both tracks shows its pose's figure (arms forward from the side, where its arms
    show), every gate that fell shows its pose in its open lane, and the figures are on the screen:
    white strokes (the figures' colour; the texts are grey or the player's) above every lane."""
    lanes = next(s["game_state"]["lanes"] for s in feed if s["game_state"].get("lanes"))
    views = {pose: "side" if pose == "arms_forward" else "front" for pose in lanes}
    gates: dict[str, dict[int, str]] = {}  # per track, the pose of every gate the server sent
    for snapshot in feed:
        for slot, track in snapshot["game_state"].get("tracks", {}).items():
            for gate in track["gates"]:
                gates.setdefault(slot, {})[gate["index"]] = gate["pose"]
    shown = record["shown"]
    for slot in ("0", "1"):
        assert shown[f"lanes_{slot}"] == [",".join(f"{pose}:{views[pose]}" for pose in lanes)]
        drawn = {}
        for value in shown[f"gates_{slot}"]:
            for item in filter(None, value.split(",")):
                index, pose, view = item.split(":")
                assert view == views[pose], item
                drawn[int(index)] = pose
        assert drawn == gates[slot]  # each gate shown with the pose the server sent for it, none missed
    image = cv2.imread(str(shot))
    white = np.all(image >= 250, axis=2)
    panel = np.all(np.abs(image.astype(int) - (0x30, 0x27, 0x1F)) <= 2, axis=2)  # the lanes (Ui.PANEL, BGR)
    lanes_top = int(np.flatnonzero(panel.sum(axis=1) > image.shape[1] // 4)[0])
    header = white[: lanes_top - 40]  # above the lanes, clear of a gate just come in (its box sticks out 36 px)
    columns = np.flatnonzero(header.sum(axis=0) >= 3)  # x where some figure has a stroke
    groups = np.split(columns, np.flatnonzero(np.diff(columns) > 8) + 1)
    assert len(groups) == 2 * len(lanes), [(g[0], g[-1]) for g in groups]  # one figure per lane
