"""The Godot display against the real server on loopback, phones played by `taiso replay`:
- an exercise session of two (one with a 200-character name): lobby → calibration → exercise →
  results with the right names and the repetitions the server reports; the lobby's QR code;
- the display's network cut mid-session: reconnect, resume with last_seq, the right results;
- a live rhythm game: lobby → calibration → countdown → rhythm → results with the round's points.
(Whack-a-mole needs two coordinated players: test_godot_games.py drives it with simulated ones.)"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from integration.serverkit import Deployment, DisplayRecorder

from e2e.godotkit import ROOT, Display, replay_phone
from e2e.phone_capture.tcp_relay import TcpRelay

STREAM = ROOT / "tests" / "data" / "streams" / "pose2_forward.jsonl"
HUGE_NAME = "Grandmother of the whole neighbourhood " * 5


def test_the_display_follows_a_live_session_from_lobby_to_results(deployment: Deployment, tmp_path: Path) -> None:
    people = [deployment.ada.participant("Hana"), deployment.ada.participant(HUGE_NAME.strip()[:200])]
    session = deployment.ada.session([p["id"] for p in people], template="pose2")
    codes = [p["join_code"] for p in session["players"]]
    display = Display(
        tmp_path,
        f"--server={deployment.server.ws}",
        f"--session={session['id']}",
        f"--token={session['display_token']}",
        "--exit-on=results",
        "--timeout=150",
    )
    watcher = DisplayRecorder(deployment.server, session)  # what the server sent, to compare with
    display.wait_screen("lobby")
    # they leave: the last repetition is scored
    phones = [replay_phone(deployment, STREAM, code, stay=False) for code in codes]
    for phone in phones:
        out, _ = phone.communicate(timeout=120)
        assert phone.returncode == 0, out
    last = watcher.wait_snapshot(
        lambda s: all(p["exercises_done"] >= 1 for p in s["players"]) and len(s["players"]) == 2, timeout=60
    )
    # Both have left: back to the lobby, with every result. Only then end the session: Godot's
    # WebSocketPeer can drop the server's very last snapshot when the close arrives with it.
    display.wait_screen("lobby", times=2)
    r = deployment.ada.post(f"/api/sessions/{session['id']}/end")
    assert r.status_code in (200, 204), r.text
    status, record = display.wait(timeout_s=120)
    watcher.close()
    assert status == 0 and not display.errors(), (record, display.errors())

    screens = record["screens"]
    assert screens[0] == "lobby" and screens[-1] == "results"
    # tracking needs no T-pose (issue 15): the calibration screen shows only while nobody is tracked
    assert screens.index("lobby") < screens.index("exercise") < screens.index("results")
    assert "calibration" not in screens or screens.index("calibration") < screens.index("exercise")
    assert screens[-2] == "lobby"
    assert record["connection"][:2] == ["connecting", "live"] and record["connection"][-1] == "ended"
    assert record["players"]["0"] == "Hana"
    assert len(record["players"]["1"]) == 24 and record["players"]["1"].startswith("Grandmother of the")
    final = {str(p["slot"]): p for p in watcher.snapshots[-1]["players"]}
    assert last["players"] and set(final) == {"0", "1"}
    repetitions = {e["seq"]: e for s in watcher.snapshots for e in s["events"] if e["kind"] == "exercise_result"}
    for slot, player in final.items():
        shown = record["results"][slot]
        assert shown["exercises_done"] == player["exercises_done"] >= 1
        matches = [e["data"]["quality"] for e in repetitions.values() if e["player"] == int(slot)]
        assert shown["quality"] == pytest.approx(sum(matches) / len(matches), abs=1e-3)  # the mean movement match

    # The lobby's QR code is the capture page link of the first player's code, readable by a camera.
    lobby = cv2.imread(str(tmp_path / "display-lobby.png"))
    text, _, _ = cv2.QRCodeDetector().detectAndDecode(lobby[:, : lobby.shape[1] // 2])
    assert text == f"{deployment.server.http}/capture?code={codes[0]}"
    for screen in set(screens):
        assert (tmp_path / f"display-{screen}.png").stat().st_size > 10_000
    display.keep_screenshots()


def test_the_display_reconnects_and_resumes_when_the_network_drops(deployment: Deployment, tmp_path: Path) -> None:
    session = deployment.ada.session([deployment.ada.participant("Kenji")["id"]], template="pose2")
    code = session["players"][0]["join_code"]
    relay = TcpRelay(deployment.server.port)  # the display's network: cut like a dropped Wi-Fi
    display = Display(
        tmp_path,
        f"--server=ws://127.0.0.1:{relay.port}",
        f"--session={session['id']}",
        f"--token={session['display_token']}",
        f"--codes={code}",
        "--exit-on=results",
        "--timeout=150",
        screenshots=False,
    )
    watcher = DisplayRecorder(deployment.server, session)
    try:
        display.wait_screen("lobby")
        # leaves at the end: its last repetition is scored then
        phone = replay_phone(deployment, STREAM, code, stay=False)
        display.wait_screen("exercise")
        assert relay.drop_all() >= 1  # the WebSocket, and the coach's motion request if still open
        out, _ = phone.communicate(timeout=120)
        assert phone.returncode == 0, out
        # Back in the lobby once the player has left, with every result; only then end the session
        # (as above: the very last snapshot may not reach the display).
        display.wait_screen("lobby", times=2)
        r = deployment.ada.post(f"/api/sessions/{session['id']}/end")
        assert r.status_code in (200, 204), r.text
        status, record = display.wait(timeout_s=120)
    finally:
        relay.close()
        watcher.close()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["connection"] == ["connecting", "live", "reconnecting", "live", "ended"]
    assert len(record["replayed"]) == 2 and record["replayed"][1] >= 0  # resubscribed with last_seq
    assert [s for s in record["screens"] if s != "calibration"] == ["lobby", "exercise", "lobby", "results"]
    assert record["players"] == {"0": "Kenji"}
    final = watcher.snapshots[-1]["players"][0]
    assert record["results"]["0"]["exercises_done"] == final["exercises_done"] >= 1
    shown = {e["seq"] for s in watcher.snapshots for e in s["events"] if e["kind"] == "exercise_result"}
    assert len(shown) == final["exercises_done"]  # every result was one event, none lost in the drop


def test_the_display_follows_a_live_rhythm_game(deployment: Deployment, tmp_path: Path) -> None:
    stream = tmp_path / "arms.jsonl"
    subprocess.run([sys.executable, "-m", "server.cli", "synth", "arms_side", "-o", str(stream), "--noise", "1",
                    "--repeat", "6"], check=True, capture_output=True, cwd=ROOT)  # fmt: skip
    person = deployment.ada.participant("Hana")
    r = deployment.ada.post(
        "/api/sessions",
        json={
            "game": "rhythm",
            "participants": [person["id"]],
            "seed": 1,
            "options": {"tempo_bpm": 120, "gates": 2, "rounds": 1, "chart": ["arms_side", "arms_side"]},
        },
    )
    assert r.status_code == 201, r.text
    session = r.json()
    code = session["players"][0]["join_code"]
    display = Display(
        tmp_path / "display",
        f"--server={deployment.server.ws}",
        f"--session={session['id']}",
        f"--token={session['display_token']}",
        f"--codes={code}",
        "--exit-on=results",
        "--timeout=150",
        screenshots=False,
    )
    watcher = DisplayRecorder(deployment.server, session)
    try:
        display.wait_screen("lobby")
        phone = replay_phone(deployment, stream, code, stay=False)
        status, record = display.wait(timeout_s=150)
        phone.kill()
        phone.communicate()
    finally:
        watcher.close()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"] == ["lobby", "calibration", "countdown", "rhythm", "results"]
    assert record["players"] == {"0": "Hana"} and record["beats"] >= 4
    results = [e for s in watcher.snapshots for e in s["game_state"].get("events", []) if e["kind"] == "round_result"]
    points = results[-1]["data"]["points"]
    assert results[-1]["data"]["passed"] >= 1 and points > 100  # the stream holds arms_side: the chart's gates
    assert record["results"]["0"]["score"] == pytest.approx(points, abs=0.5)
