"""The games run live: a rhythm session through the real server, with staff pause and resume."""

from __future__ import annotations

import asyncio
import subprocess
import sys
import threading

from sqlalchemy import select

from integration.serverkit import Deployment, DisplayRecorder
from server.db.engine import make_engine, session_factory
from server.db.models import ExerciseResult
from server.realtime.phone_client import replay


def test_rhythm_game_runs_live_and_staff_can_pause_it(deployment: Deployment, tmp_path) -> None:
    stream = tmp_path / "arms.jsonl"
    subprocess.run([sys.executable, "-m", "server.cli", "synth", "arms_side", "-o", str(stream), "--noise", "1",
                    "--repeat", "6"], check=True, capture_output=True)  # fmt: skip
    ada = deployment.ada
    person = ada.participant("Rhythm player")
    too_fast = ada.post("/api/sessions", json={"game": "rhythm", "participants": [person["id"]],
                                               "options": {"tempo_bpm": 1000}})  # fmt: skip
    assert too_fast.status_code == 422 and too_fast.json()["detail"]["code"] == "game.error.tempo"
    unknown = ada.post("/api/sessions", json={"game": "rhythm", "participants": [person["id"]],
                                             "options": {"volume": 11}})  # fmt: skip
    assert unknown.status_code == 422 and unknown.json()["detail"]["code"] == "game.error.unknown_option"
    r = ada.post("/api/sessions", json={"game": "rhythm", "participants": [person["id"]], "seed": 1,
                                        "options": {"tempo_bpm": 50}})  # fmt: skip
    assert r.status_code == 201, r.text
    game = r.json()
    assert ada.post(f"/api/sessions/{game['id']}/pause").json()["detail"]["code"] == "session_not_live"
    display = DisplayRecorder(deployment.server, game)
    phone = threading.Thread(
        target=lambda: asyncio.run(
            replay(stream, deployment.server.ws + "/ws/capture", game["players"][0]["join_code"], speed=1.0)
        )
    )
    phone.start()
    playing = display.wait_snapshot(lambda s: s["game_state"].get("phase") in ("countdown", "play"), timeout=60)
    assert playing["game"] == "rhythm" and playing["players"]
    skeleton, frame = playing["players"][0]["keypoints"], playing["players"][0]["last_frame"]
    assert len(skeleton) == 17 and skeleton[5] is not None and 0 < skeleton[5][0] < frame["width"]
    paused = ada.post(f"/api/sessions/{game['id']}/pause")
    assert paused.status_code == 200, paused.text
    display.wait_snapshot(lambda s: s["game_state"].get("staff_paused") is True, timeout=10)
    assert ada.post(f"/api/sessions/{game['id']}/resume").status_code == 200
    display.wait_snapshot(lambda s: s["game_state"].get("staff_paused") is False, timeout=10)
    assert playing["game_state"]["tempo_bpm"] == 50  # the session's tempo reached the room
    phone.join(timeout=120)
    assert ada.post(f"/api/sessions/{game['id']}/end").status_code == 200
    display.close()
    with session_factory(make_engine(deployment.database_url))() as db:
        rows = list(db.scalars(select(ExerciseResult).where(ExerciseResult.session_id == game["id"])))
    assert rows and all(r.round is not None and r.quality is not None for r in rows)


def test_a_display_resuming_with_last_seq_gets_every_event_since_of_every_kind(
    deployment: Deployment, tmp_path
) -> None:
    """One numbered stream per session: the game's events (phase changes, the countdown, the round
    starting) are numbered with the players', and a display that comes back with `last_seq` is
    sent every one of them since, in order, without a gap."""
    stream = tmp_path / "arms.jsonl"
    subprocess.run([sys.executable, "-m", "server.cli", "synth", "arms_side", "-o", str(stream), "--noise", "1",
                    "--repeat", "2"], check=True, capture_output=True)  # fmt: skip
    ada = deployment.ada
    person = ada.participant("Resuming display")
    game = ada.post("/api/sessions", json={"game": "rhythm", "participants": [person["id"]], "seed": 1,
                                           "options": {"gates": 2, "rounds": 1}}).json()  # fmt: skip
    first = DisplayRecorder(deployment.server, game)
    phone = threading.Thread(
        target=lambda: asyncio.run(
            replay(stream, deployment.server.ws + "/ws/capture", game["players"][0]["join_code"], speed=1.0)
        )
    )
    phone.start()
    joined = first.wait_for(lambda e: e["kind"] == "player_joined")
    first.close()  # the display's network drops; the game goes on without it
    watcher = DisplayRecorder(deployment.server, game)  # another display, watching all along
    watcher.wait_for(lambda e: e["kind"] == "round_started", timeout=60)
    second = DisplayRecorder(deployment.server, game, last_seq=joined["seq"])
    started = second.wait_for(lambda e: e["kind"] == "round_started", timeout=10)
    replayed = [e for e in second.events() if e["seq"] <= started["seq"]]
    assert second.subscribed["replayed"] >= len(replayed) - 1
    assert [e["seq"] for e in replayed] == list(range(joined["seq"] + 1, started["seq"] + 1))  # no gap
    kinds = {e["kind"] for e in replayed}
    assert {"phase_changed", "countdown", "round_started", "calibrated"} <= kinds, kinds
    phases = [e["data"]["phase"] for e in replayed if e["kind"] == "phase_changed"]
    assert phases[:3] == ["calibration", "countdown", "play"], phases
    seen = {e["seq"]: e for e in watcher.events()}
    assert all(seen[e["seq"]] == e for e in replayed if e["seq"] in seen)  # the same stream for all
    phone.join(timeout=120)
    assert ada.post(f"/api/sessions/{game['id']}/end").status_code == 200
    for display in (watcher, second):
        display.close()
