"""A session ends by itself when its game is over (issue 18: it stayed "Running" and late phones
were told "All set!"): the displays get the results and close 4011, the session is `ended`, and a
phone that comes late is refused with `session_ended` (the phone page: "The session has ended")."""

from __future__ import annotations

import asyncio
import subprocess
import sys
import threading
import time

from integration.serverkit import CAMERA, Deployment, DisplayRecorder, recv, send, ws_connect
from server.realtime.phone_client import replay


def test_a_finished_game_ends_its_session_and_refuses_late_phones(deployment: Deployment, tmp_path) -> None:
    stream = tmp_path / "arms.jsonl"
    subprocess.run([sys.executable, "-m", "server.cli", "synth", "arms_side", "-o", str(stream), "--noise", "1",
                    "--repeat", "4"], check=True, capture_output=True)  # fmt: skip
    ada = deployment.ada
    person = ada.participant("Quick player")
    r = ada.post(
        "/api/sessions",
        json={
            "game": "rhythm",
            "participants": [person["id"]],
            "seed": 1,
            "options": {"tempo_bpm": 120, "gates": 1, "rounds": 1, "chart": ["arms_side"]},
        },
    )
    assert r.status_code == 201, r.text
    game = r.json()
    code = game["players"][0]["join_code"]
    display = DisplayRecorder(deployment.server, game)
    phone = threading.Thread(
        target=lambda: asyncio.run(replay(stream, deployment.server.ws + "/ws/capture", code, speed=1.0))
    )
    phone.start()
    display.wait_snapshot(lambda s: s["game_state"].get("phase") == "finished", timeout=120)
    display._thread.join(timeout=30)  # nobody ends it: the server closes the display by itself
    assert display.close_code == 4011
    assert display.events()[-1]["kind"] == "session_ended"
    deadline = time.monotonic() + 30  # stored right after the sockets are closed
    while ada.get(f"/api/sessions/{game['id']}").json()["status"] != "ended":
        assert time.monotonic() < deadline, "the session was not marked ended"
        time.sleep(0.1)
    phone.join(timeout=60)
    late = ws_connect(deployment.server, "/ws/capture")
    send(late, {"type": "join", "v": 1, "id": "j1", "code": code, "camera": CAMERA})
    answer = recv(late)
    assert answer["type"] == "error" and answer["code"] == "session_ended", answer
    late.close()
