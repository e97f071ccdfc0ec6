"""`GET /api/games` and `GET /api/participants/{id}/sessions` (server/api/dashboard_data.py):
who may read them, paging, and the scores they carry."""

from __future__ import annotations

from integration.dashboardkit import bulk_sessions, staff_id
from integration.serverkit import Deployment


def test_games_are_the_ones_a_session_accepts(deployment: Deployment) -> None:
    games = deployment.carl.get("/api/games").json()
    assert "exercise" in games
    person = deployment.ada.participant("Gamer")
    assert (
        deployment.ada.post("/api/sessions", json={"game": "no_such_game", "participants": [person["id"]]}).json()[
            "detail"
        ]["code"]
        == "unknown_game"
    )


def test_a_participants_sessions_are_paged_newest_first(deployment: Deployment) -> None:
    person = deployment.ada.participant("Paged Pat")
    bulk_sessions(deployment, person["id"], 45)
    first = deployment.ada.get(f"/api/participants/{person['id']}/sessions", params={"limit": 20}).json()
    assert (first["total"], first["offset"], first["limit"], len(first["sessions"])) == (45, 0, 20, 20)
    last = deployment.ada.get(f"/api/participants/{person['id']}/sessions", params={"offset": 40, "limit": 20}).json()
    assert len(last["sessions"]) == 5
    created = [s["created_at"] for s in first["sessions"] + last["sessions"]]
    assert created == sorted(created, reverse=True)
    row = first["sessions"][0]
    assert (row["game"], row["template"], row["exercises"], row["best_dtw"]) == ("exercise", "pose1", 1, 10.0)
    assert deployment.ada.get(f"/api/participants/{person['id']}/sessions", params={"limit": 101}).status_code == 422


def test_caregivers_read_the_sessions_of_their_participants_only(deployment: Deployment) -> None:
    mine, other = deployment.ada.participant("Carl's"), deployment.ada.participant("Not Carl's")
    assert deployment.ada.put(f"/api/staff/{staff_id(deployment, 'carl')}/participants/{mine['id']}").status_code == 204
    session = deployment.ada.session([mine["id"], other["id"]])
    assert deployment.carl.get(f"/api/sessions/{session['id']}").status_code == 404  # staff ran it
    page = deployment.carl.get(f"/api/participants/{mine['id']}/sessions").json()
    assert [s["id"] for s in page["sessions"]] == [session["id"]] and page["sessions"][0]["exercises"] == 0
    assert "players" not in page["sessions"][0]  # nothing about the other players
    assert deployment.carl.get(f"/api/participants/{other['id']}/sessions").status_code == 404
    assert deployment.bob.get(f"/api/participants/{mine['id']}/sessions").status_code == 404
