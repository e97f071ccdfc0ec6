"""Boccia live: two replayed phones throw through the real server, the display sees the court, the
throws and ends land in boccia_throws / boccia_ends (SQLite, and PostgreSQL when configured)."""

from __future__ import annotations

import asyncio
import subprocess
import sys
import threading

from sqlalchemy import select

from integration.serverkit import Deployment, DisplayRecorder
from server.db.engine import make_engine, session_factory
from server.db.models import BocciaEnd, BocciaThrow
from server.realtime.phone_client import ReplayError, replay


def _game(snapshot: dict) -> dict:
    return snapshot["game_state"]


def test_boccia_match_runs_live_and_is_stored(deployment: Deployment, tmp_path) -> None:
    streams = []
    for seed in (1, 2):  # a player who swings every few seconds for about 150 s
        path = tmp_path / f"throws{seed}.jsonl"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "server.cli",
                "boccia",
                "--synth-stream",
                str(path),
                "--throws",
                "40",
                "--seed",
                str(seed),
            ],
            check=True,
            capture_output=True,
        )
        streams.append(path)
    ada = deployment.ada
    red, blue = ada.participant("Boccia red"), ada.participant("Boccia blue")
    bad = ada.post("/api/sessions", json={"game": "boccia", "participants": [red["id"]], "options": {"ends": 0}})
    assert bad.status_code == 422 and bad.json()["detail"]["code"] == "game.error.boccia_ends"
    r = ada.post(
        "/api/sessions",
        json={
            "game": "boccia",
            "participants": [red["id"], blue["id"]],
            "seed": 1,
            "options": {"ends": 1, "balls_per_side": 1, "end_result_s": 1.0},
        },
    )
    assert r.status_code == 201, r.text
    game = r.json()
    display = DisplayRecorder(deployment.server, game)
    cut_off: list[ReplayError] = []

    def phone(path, slot: int) -> None:  # streams outlast the match: ending the session closes the phones
        try:
            asyncio.run(replay(path, deployment.server.ws + "/ws/capture", game["players"][slot]["join_code"]))
        except ReplayError as exc:
            cut_off.append(exc)

    phones = [threading.Thread(target=phone, args=(p, s)) for s, p in enumerate(streams)]
    for thread in phones:
        thread.start()
    throwing = display.wait_snapshot(lambda s: _game(s).get("stage") == "throw" and _game(s).get("turn"), timeout=120)
    assert throwing["game"] == "boccia"
    state = _game(throwing)
    assert state["phase"] == "play" and state["court_status"] == "ready" and state["camera"] == "ok"
    assert state["turn"] == {"side": "red", "slot": 0, "participant": "Boccia red", "jack": True, "robot": "jack"}
    assert [b["robot"] for b in state["balls"]] == ["red1", "blue1"] and state["court"]["view_m"] == [3.2, 2.4]
    assert all(b["tracked"] and len(b["position"]) == 2 for b in [state["jack"], *state["balls"]])
    done = display.wait_snapshot(lambda s: _game(s).get("ends_scored"), timeout=420)
    scored = _game(done)["ends_scored"]
    kinds = [e["kind"] for s in display.snapshots for e in _game(s).get("events", [])]
    assert {"boccia_turn", "boccia_throw", "boccia_ball_stopped", "boccia_end"} <= set(kinds)
    assert ada.post(f"/api/sessions/{game['id']}/end").status_code == 200
    display.close()
    for thread in phones:
        thread.join(timeout=120)
    assert not any(t.is_alive() for t in phones)
    assert all(exc.code == "connection_closed" for exc in cut_off), cut_off
    with session_factory(make_engine(deployment.database_url))() as db:
        throws = list(
            db.scalars(select(BocciaThrow).where(BocciaThrow.session_id == game["id"]).order_by(BocciaThrow.throw_no))
        )
        ends = list(db.scalars(select(BocciaEnd).where(BocciaEnd.session_id == game["id"])))
    assert [(t.end_no, t.throw_no, t.ball, t.participant_id) for t in throws] == [
        (1, 1, "red1", red["id"]),
        (1, 2, "blue1", blue["id"]),
    ]
    assert len(ends) == 1 and ends[0].end_no == 1
    points = scored[0]["points"]
    assert ends[0].points == max(points.values())
    winner = {"red": red["id"], "blue": blue["id"]}.get(scored[0]["side"])
    assert ends[0].winner_participant_id == winner and ends[0].winner_side == scored[0]["side"]
    api = ada.get(f"/api/sessions/{game['id']}/boccia").json()
    assert [t["ball"] for t in api["throws"]] == ["red1", "blue1"] and api["ends"][0]["points"] == ends[0].points
    assert api["ends"][0]["winner_side"] == ends[0].winner_side
    assert [t["distance_m"] for t in api["throws"]] == [t.distance_m for t in throws]
    mine = ada.get(f"/api/participants/{blue['id']}/boccia-throws").json()
    assert [(t["session_id"], t["ball"]) for t in mine] == [(game["id"], "blue1")]
