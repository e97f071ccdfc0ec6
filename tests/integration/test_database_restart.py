"""A database that restarts mid-session: the session goes on, the results it finished while the
database was down are written once it is back (the session's writer keeps and retries them), and
whoever needs the database meanwhile is told to try again in a moment (in English or Japanese)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from sqlalchemy import Engine, func, select

from integration.dashboardkit import dashboard
from integration.pgcluster import PostgresCluster
from integration.serverkit import (
    POSTGRES_URL,
    DisplayRecorder,
    close_code,
    deploy,
    join,
    keypoints_message,
    recv,
    send,
    ws_connect,
)
from server.db.engine import make_engine, session_factory
from server.db.models import ExerciseResult
from server.estimation import synthetic
from server.estimation.templates import load_template
from server.protocol.errors import CloseCode

pytestmark = pytest.mark.skipif(not POSTGRES_URL, reason="needs PostgreSQL (scripts/test installs it)")


def _stored(engine: Engine, session_id: int) -> int:
    with session_factory(engine)() as db:
        return db.scalar(select(func.count(ExerciseResult.id)).where(ExerciseResult.session_id == session_id))


def _play(ws, frames: list) -> None:
    """Lockstep, at most 80 frames a second: a phone sends 30, and the server closes a socket that
    sends more than 100 messages a second for long (issue 17); an idle machine acks within a few ms."""
    for line in frames:
        sent = time.monotonic()
        send(ws, keypoints_message(line))
        while recv(ws)["type"] != "ack":
            pass
        time.sleep(max(0.0, 0.0125 - (time.monotonic() - sent)))


def test_results_finished_while_the_database_restarts_are_written_when_it_is_back() -> None:
    cluster = PostgresCluster()
    try:
        cluster.start()
        engine = make_engine(cluster.url)  # one pool, pinged again after the restart
        dep = deploy(cluster.url)
        person, latecomer = dep.ada.participant("Steady player"), dep.ada.participant("Late player")
        game = dep.ada.session([person["id"], latecomer["id"]])
        staff = dashboard(dep.server.http, "ada", lang="ja")
        tpl = load_template("pose1").angles
        lead_in = synthetic.tpose_lead_in(tpl[0])
        angles = np.concatenate([lead_in, tpl, tpl, tpl[:10]])
        camera = synthetic.Camera(id="front")
        _, frames = synthetic.to_stream([synthetic.render(angles, [camera], noise_px=1.0)], [camera])
        first_rep_done = len(lead_in) + len(tpl) + 15  # the first repetition is over and counted
        display = DisplayRecorder(dep.server, game)
        ws, welcome = join(
            dep.server, game["players"][0]["join_code"], camera=camera.info().model_dump(exclude_none=True)
        )
        assert welcome["type"] == "welcome"
        _play(ws, frames[:first_rep_done])
        display.wait_for(lambda e: e["kind"] == "exercise_result")
        deadline = time.monotonic() + 10
        while _stored(engine, game["id"]) < 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _stored(engine, game["id"]) == 1

        cluster.stop()
        _play(ws, frames[first_rep_done:])  # the phone never notices
        results = [e for e in display.events() if e["kind"] == "exercise_result"]
        display.wait_for(lambda e: e["kind"] == "exercise_result" and e["seq"] > results[0]["seq"])
        assert display.snapshots[-1]["players"][0]["status"] == "tracking"
        # Meanwhile whoever needs the database is told to come back in a moment:
        late, refused = join(dep.server, game["players"][1]["join_code"])
        assert refused["type"] == "error" and refused["code"] == "database_unavailable"
        assert close_code(late) == CloseCode.TRY_AGAIN_LATER
        screen = ws_connect(dep.server, "/ws/display")
        send(screen, {"type": "subscribe", "v": 1, "session": game["id"], "token": game["display_token"]})
        assert recv(screen)["code"] == "database_unavailable" and close_code(screen) == CloseCode.TRY_AGAIN_LATER
        api = dep.ada.get("/api/participants")
        assert api.status_code == 503 and api.headers["retry-after"] == "5"
        assert api.json()["detail"]["code"] == "database_unavailable"
        page = staff.get("/dashboard/participants")
        assert page.status_code == 503 and "データベース" in page.text

        cluster.start()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if _stored(engine, game["id"]) == 2:
                    break
            except Exception:  # the database is still starting
                pass
            time.sleep(0.2)
        assert _stored(engine, game["id"]) == 2  # written once, not lost, not doubled
        late, welcome = join(dep.server, game["players"][1]["join_code"])
        assert welcome["type"] == "welcome" and welcome["player"] == 1  # and back in
        late.close()
        assert dep.ada.post(f"/api/sessions/{game['id']}/end").status_code == 200
        summary = dep.ada.get(f"/api/sessions/{game['id']}/summary").json()
        assert summary["exercises"] == 2  # two repetitions; the unfinished one is not a repetition
        ws.close()
        display.close()
        dep.server.stop()
        engine.dispose()
    finally:
        cluster.remove()
