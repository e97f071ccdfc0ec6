"""REST API and its access rules, on SQLite and PostgreSQL (one rule, one test)."""

from __future__ import annotations

import re
from datetime import UTC, datetime, timedelta

import httpx
import pytest
from sqlalchemy import func, select

from integration.serverkit import PASSWORD, Api, Deployment, admin_cli
from server.db.engine import make_engine, session_factory
from server.db.models import Participant, Staff
from server.db.results import ExerciseOutcome, record_result

SQLISH = "Robert'); DROP TABLE participants;--"


def _count(dep: Deployment, model: type) -> int:
    with session_factory(make_engine(dep.database_url))() as db:
        return db.scalar(select(func.count()).select_from(model))


def _staff_id(dep: Deployment, username: str) -> int:
    with session_factory(make_engine(dep.database_url))() as db:
        return db.scalar(select(Staff.id).where(Staff.username == username))


def test_login_needs_the_right_password(deployment: Deployment) -> None:
    client = httpx.Client(base_url=deployment.server.http)
    bad = client.post("/api/auth/token", data={"username": "ada", "password": "wrong password"})
    assert bad.status_code == 401 and bad.json()["detail"]["code"] == "login_failed"
    nobody = client.post("/api/auth/token", data={"username": "nobody", "password": PASSWORD})
    assert nobody.status_code == 401
    assert client.get("/api/participants").status_code == 401
    forged = client.get("/api/participants", headers={"Authorization": "Bearer forged"})
    assert forged.status_code == 401 and forged.json()["detail"]["code"] == "token_invalid"
    assert deployment.ada.get("/api/me").json()["role"] == "admin"


def test_passwords_are_stored_as_argon2_hashes(deployment: Deployment) -> None:
    with session_factory(make_engine(deployment.database_url))() as db:
        hashes = list(db.scalars(select(Staff.password_hash)))
    assert hashes and all(h.startswith("$argon2id$") and PASSWORD not in h for h in hashes)


def test_admin_manages_participants_caregiver_may_not(deployment: Deployment) -> None:
    person = deployment.ada.participant("Hana")
    assert person["consent"] is True and person["consent_at"]
    assert deployment.carl.post("/api/participants", json={"display_name": "X"}).status_code == 403
    renamed = deployment.ada.patch(f"/api/participants/{person['id']}",
                                   json={"display_name": "Hana S.", "consent": False})
    assert renamed.json()["display_name"] == "Hana S." and renamed.json()["consent_at"] is None
    assert deployment.carl.get("/api/staff").status_code == 403


def test_caregiver_reads_only_assigned_participants(deployment: Deployment) -> None:
    mine = deployment.ada.participant("Mine")
    other = deployment.ada.participant("Other")
    carl = _staff_id(deployment, "carl")
    assert deployment.ada.put(f"/api/staff/{carl}/participants/{mine['id']}").status_code == 204
    listed = [p["id"] for p in deployment.carl.get("/api/participants").json()]
    assert mine["id"] in listed and other["id"] not in listed
    assert deployment.carl.get(f"/api/participants/{mine['id']}").status_code == 200
    for path in ("", "/results", "/progress"):
        r = deployment.carl.get(f"/api/participants/{other['id']}{path}")
        assert r.status_code == 404 and r.json()["detail"]["code"] == "participant_not_found"
    assert deployment.carl.patch(f"/api/participants/{mine['id']}",
                                 json={"consent": False}).status_code == 403


def test_nobody_reads_another_centres_data(deployment: Deployment) -> None:
    theirs = deployment.bob.participant("Harbour person")
    ours = deployment.ada.participant("Sunrise person")
    session = deployment.ada.session([ours["id"]])
    assert deployment.ada.get(f"/api/participants/{theirs['id']}").status_code == 404
    assert theirs["id"] not in [p["id"] for p in deployment.ada.get("/api/participants").json()]
    assert deployment.bob.get(f"/api/sessions/{session['id']}").status_code == 404
    assert deployment.bob.get(f"/api/sessions/{session['id']}/results").status_code == 404
    assert deployment.bob.post(f"/api/sessions/{session['id']}/end").status_code == 404
    carl = _staff_id(deployment, "carl")
    assert deployment.bob.put(f"/api/staff/{carl}/participants/{theirs['id']}").status_code == 404
    assert deployment.bob.post("/api/sessions", json={
        "template": "pose1", "participants": [ours["id"]]}).status_code == 404
    assert all(s["id"] != session["id"] for s in deployment.bob.get("/api/sessions").json())


def test_session_creation_gives_short_expiring_codes_and_a_display_token(
        deployment: Deployment) -> None:
    a, b = deployment.ada.participant("A"), deployment.ada.participant("B")
    session = deployment.ada.session([a["id"], b["id"]])
    codes = [p["join_code"] for p in session["players"]]
    assert all(re.fullmatch(r"[0-9]{6}", c) for c in codes) and len(set(codes)) == 2
    expires = datetime.fromisoformat(session["players"][0]["join_code_expires_at"])
    assert datetime.now(UTC) < expires.astimezone(UTC) < datetime.now(UTC) + timedelta(hours=4)
    assert len(session["display_token"]) >= 24
    assert "display_token" not in deployment.ada.get(f"/api/sessions/{session['id']}").json()
    renewed = deployment.ada.post(f"/api/sessions/{session['id']}/players/0/code").json()
    assert renewed["players"][0]["join_code"] != codes[0]


def test_caregiver_sessions_only_with_assigned_participants(deployment: Deployment) -> None:
    mine, other = deployment.ada.participant("C1"), deployment.ada.participant("C2")
    carl = _staff_id(deployment, "carl")
    deployment.ada.put(f"/api/staff/{carl}/participants/{mine['id']}")
    ok = deployment.carl.post("/api/sessions", json={"template": "pose1",
                                                     "participants": [mine["id"]]})
    assert ok.status_code == 201
    refused = deployment.carl.post("/api/sessions", json={"template": "pose1",
                                                          "participants": [other["id"]]})
    assert refused.status_code == 404
    admin_session = deployment.ada.session([other["id"]])
    assert deployment.carl.get(f"/api/sessions/{admin_session['id']}").status_code == 404


@pytest.mark.parametrize("body, code", [
    ({"template": "no_such_template", "participants": [1]}, "unknown_template"),
    ({"game": "chess", "template": "pose1", "participants": [1]}, "unknown_game"),
    ({"participants": [1]}, "template_required"),
    ({"template": "pose1", "participants": []}, "invalid_request"),
    ({"template": "pose1", "participants": [1], "extra": 1}, "invalid_request"),
])
def test_bad_session_requests_say_what_is_wrong(deployment: Deployment, body: dict,
                                                code: str) -> None:
    r = deployment.ada.post("/api/sessions", json=body)
    assert r.status_code == 422 and r.json()["detail"]["code"] == code


def test_sql_looking_names_are_stored_verbatim(deployment: Deployment) -> None:
    before = _count(deployment, Participant)
    person = deployment.ada.participant(SQLISH)
    assert deployment.ada.get(f"/api/participants/{person['id']}").json()["display_name"] == SQLISH
    assert _count(deployment, Participant) == before + 1
    r = deployment.ada.post("/api/staff", json={"username": "x' OR '1'='1", "password": "p" * 12,
                                                "display_name": SQLISH, "role": "caregiver"})
    assert r.status_code == 422  # user names are restricted to letters, digits and ._@-
    r = deployment.ada.post("/api/participants", json={"display_name": "bad\x00name"})
    assert r.status_code == 422 and _count(deployment, Participant) == before + 1
    results = deployment.ada.get("/api/participants/1/results", params={"template": SQLISH})
    assert results.status_code in (200, 404)


def test_progress_per_exercise_over_time(deployment: Deployment) -> None:
    person = deployment.ada.participant("Progress")
    session = deployment.ada.session([person["id"]])
    start = datetime(2026, 1, 1, 10, tzinfo=UTC)
    with session_factory(make_engine(deployment.database_url))() as db:
        for day, (template, score) in enumerate([("pose1", 30.0), ("pose2", 50.0),
                                                 ("pose1", 20.0), ("pose1", 25.0)]):
            at = start + timedelta(days=day)
            record_result(db, ExerciseOutcome(
                session_id=session["id"], participant_id=person["id"], template=template,
                dtw_score=score, pose_accuracy=0.5, duration_s=4.0, frames=120,
                started_at=at, ended_at=at + timedelta(seconds=4)))
    progress = {p["template"]: p for p in
                deployment.ada.get(f"/api/participants/{person['id']}/progress").json()}
    assert set(progress) == {"pose1", "pose2"}
    assert [pt["dtw_score"] for pt in progress["pose1"]["points"]] == [30.0, 20.0, 25.0]
    assert progress["pose1"]["best_dtw"] == 20.0 and progress["pose1"]["latest_dtw"] == 25.0
    only = deployment.ada.get(f"/api/participants/{person['id']}/results",
                              params={"template": "pose2"}).json()
    assert [r["dtw_score"] for r in only] == [50.0]


def test_templates_and_openapi_docs(deployment: Deployment) -> None:
    assert "pose1" in deployment.ada.get("/api/templates").json()
    assert deployment.ada.get("/docs").status_code == 200
    paths = deployment.ada.get("/openapi.json").json()["paths"]
    for path in ("/api/participants", "/api/sessions", "/api/templates",
                 "/api/participants/{participant_id}/progress",
                 "/api/staff/{staff_id}/participants/{participant_id}"):
        assert path in paths


def test_admin_cli_refuses_bad_bootstrap_input(deployment: Deployment) -> None:
    url = deployment.database_url
    assert admin_cli(url, "create-centre", "Sunrise Centre") == 1  # exists already
    assert admin_cli(url, "create-centre", "   ") == 2
    assert admin_cli(url, "create-user", "--centre", "Nowhere", "--username", "zed",
                     "--password-env", "TAISO_TEST_PASSWORD") == 1
    assert admin_cli(url, "create-user", "--centre", "Sunrise Centre", "--username", "ada",
                     "--password-env", "TAISO_TEST_PASSWORD") == 1  # user name taken
    assert admin_cli(url, "create-user", "--centre", "Sunrise Centre", "--username", "shorty",
                     "--password-env", "NO_SUCH_VARIABLE") == 2  # empty password
    assert Api(deployment.server.http, "ada").get("/api/me").status_code == 200
