"""REST API and its access rules, on SQLite and PostgreSQL (one rule, one test)."""

from __future__ import annotations

import asyncio
import re
from datetime import UTC, datetime, timedelta

import httpx
import pytest
from sqlalchemy import func, select

from integration.dashboardkit import bulk_sessions
from integration.serverkit import PASSWORD, Api, Deployment, admin_cli
from server.api.sign_in_limit import SignInLimit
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
    renamed = deployment.ada.patch(
        f"/api/participants/{person['id']}", json={"display_name": "Hana S.", "consent": False}
    )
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
    assert deployment.carl.patch(f"/api/participants/{mine['id']}", json={"consent": False}).status_code == 403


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
    assert (
        deployment.bob.post("/api/sessions", json={"template": "pose1", "participants": [ours["id"]]}).status_code
        == 404
    )
    assert all(s["id"] != session["id"] for s in deployment.bob.get("/api/sessions").json())


def test_session_creation_gives_short_expiring_codes_and_a_display_token(deployment: Deployment) -> None:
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
    ok = deployment.carl.post("/api/sessions", json={"template": "pose1", "participants": [mine["id"]]})
    assert ok.status_code == 201
    refused = deployment.carl.post("/api/sessions", json={"template": "pose1", "participants": [other["id"]]})
    assert refused.status_code == 404
    admin_session = deployment.ada.session([other["id"]])
    assert deployment.carl.get(f"/api/sessions/{admin_session['id']}").status_code == 404


@pytest.mark.parametrize(
    "body, code",
    [
        ({"template": "no_such_template", "participants": [1]}, "unknown_template"),
        ({"game": "chess", "template": "pose1", "participants": [1]}, "unknown_game"),
        ({"participants": [1]}, "template_required"),
        ({"template": "pose1", "participants": []}, "invalid_request"),
        ({"template": "pose1", "participants": [1], "extra": 1}, "invalid_request"),
    ],
)
def test_bad_session_requests_say_what_is_wrong(deployment: Deployment, body: dict, code: str) -> None:
    r = deployment.ada.post("/api/sessions", json=body)
    assert r.status_code == 422 and r.json()["detail"]["code"] == code


def test_sql_looking_names_are_stored_verbatim(deployment: Deployment) -> None:
    before = _count(deployment, Participant)
    person = deployment.ada.participant(SQLISH)
    assert deployment.ada.get(f"/api/participants/{person['id']}").json()["display_name"] == SQLISH
    assert _count(deployment, Participant) == before + 1
    r = deployment.ada.post(
        "/api/staff",
        json={"username": "x' OR '1'='1", "password": "p" * 12, "display_name": SQLISH, "role": "caregiver"},
    )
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
        for day, (template, score) in enumerate([("pose1", 30.0), ("pose2", 50.0), ("pose1", 20.0), ("pose1", 25.0)]):
            at = start + timedelta(days=day)
            record_result(
                db,
                ExerciseOutcome(
                    session_id=session["id"],
                    participant_id=person["id"],
                    template=template,
                    dtw_score=score,
                    pose_accuracy=0.5,
                    duration_s=4.0,
                    frames=120,
                    started_at=at,
                    ended_at=at + timedelta(seconds=4),
                ),
            )
    progress = {p["template"]: p for p in deployment.ada.get(f"/api/participants/{person['id']}/progress").json()}
    assert set(progress) == {"pose1", "pose2"}
    assert [pt["dtw_score"] for pt in progress["pose1"]["points"]] == [30.0, 20.0, 25.0]
    assert progress["pose1"]["best_dtw"] == 20.0 and progress["pose1"]["latest_dtw"] == 25.0
    only = deployment.ada.get(f"/api/participants/{person['id']}/results", params={"template": "pose2"}).json()
    assert [r["dtw_score"] for r in only] == [50.0]


def test_templates_and_openapi_docs(deployment: Deployment) -> None:
    assert "pose1" in deployment.ada.get("/api/templates").json()
    paths = deployment.server.app.openapi()["paths"]  # served only with TAISO_API_DOCS (test_rest_hardening.py)
    for path in (
        "/api/participants",
        "/api/sessions",
        "/api/templates",
        "/api/participants/{participant_id}/progress",
        "/api/staff/{staff_id}/participants/{participant_id}",
    ):
        assert path in paths


def test_admin_cli_refuses_bad_bootstrap_input(deployment: Deployment) -> None:
    url = deployment.database_url
    assert admin_cli(url, "create-centre", "Sunrise Centre") == 1  # exists already
    assert admin_cli(url, "create-centre", "   ") == 2
    assert (
        admin_cli(
            url, "create-user", "--centre", "Nowhere", "--username", "zed", "--password-env", "TAISO_TEST_PASSWORD"
        )
        == 1
    )
    assert (
        admin_cli(
            url,
            "create-user",
            "--centre",
            "Sunrise Centre",
            "--username",
            "ada",
            "--password-env",
            "TAISO_TEST_PASSWORD",
        )
        == 1
    )  # user name taken
    assert (
        admin_cli(
            url,
            "create-user",
            "--centre",
            "Sunrise Centre",
            "--username",
            "shorty",
            "--password-env",
            "NO_SUCH_VARIABLE",
        )
        == 2
    )  # empty password
    assert Api(deployment.server.http, "ada").get("/api/me").status_code == 200


def _login_from(server: object, address: str, username: str, password: str) -> httpx.Response:
    """POST /api/auth/token as if from `address` (the app in-process; the live server sees only 127.0.0.1)."""

    async def go() -> httpx.Response:
        transport = httpx.ASGITransport(app=server.app, client=(address, 50000))  # type: ignore[attr-defined]
        async with httpx.AsyncClient(transport=transport, base_url="http://taiso.test") as client:
            return await client.post("/api/auth/token", data={"username": username, "password": password})

    return asyncio.run(go())


def test_refused_sign_ins_are_limited_per_address_and_per_user_name(deployment: Deployment) -> None:
    server = deployment.fresh_server()  # its own limiter
    try:
        for _ in range(SignInLimit().failures):
            assert _login_from(server, "10.0.0.1", "carl", "wrong password").status_code == 401
        limited = _login_from(server, "10.0.0.1", "carl", PASSWORD)  # right password, not even checked
        assert limited.status_code == 429 and limited.json()["detail"]["code"] == "too_many_sign_ins"
        assert 1 <= int(limited.headers["Retry-After"]) <= 60
        assert _login_from(server, "10.0.0.2", "carl", PASSWORD).status_code == 429  # the user name waits
        assert _login_from(server, "10.0.0.1", "ada", PASSWORD).status_code == 429  # and the address
        assert _login_from(server, "10.0.0.2", "ada", PASSWORD).status_code == 200  # others go on
        client = httpx.Client(base_url=server.http, timeout=60)  # over real HTTP, names varied: the address is limited
        for k in range(SignInLimit().failures):
            assert client.post("/api/auth/token", data={"username": f"guess{k}", "password": "x"}).status_code == 401
        r = client.post("/api/auth/token", data={"username": "bob", "password": PASSWORD})
        assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1
    finally:
        server.stop()


def test_the_limit_forgets_refusals_after_its_window() -> None:
    now = [0.0]
    limit = SignInLimit(failures=2, window_s=60.0, clock=lambda: now[0])
    assert limit.reserve("a", "carl") is None
    now[0] = 10.0
    assert limit.reserve("b", "Carl ") is None  # user names count case- and space-insensitively
    assert limit.retry_after("c", "carl") == 50 and limit.retry_after("c", "ada") is None
    assert limit.retry_after("a", "ada") is None  # one refusal from "a" only
    now[0] = 59.2
    assert limit.retry_after("c", "carl") == 1  # the first refusal leaves the window in 0.8 s
    now[0] = 60.5
    assert limit.retry_after("c", "carl") is None


def test_a_right_password_uncounts_its_try_and_spares_its_address_the_name_limit() -> None:
    limit = SignInLimit(failures=2, window_s=60.0, clock=lambda: 0.0)
    assert limit.reserve("tablet", "carl") is None
    limit.succeeded("tablet", "carl")  # carl signs in from the centre's tablet
    for _ in range(2):
        assert limit.reserve("elsewhere", "carl") is None  # someone guesses carl's password
    assert limit.reserve("elsewhere", "carl") is not None and limit.retry_after("other", "carl") is not None
    assert limit.reserve("tablet", "carl") is None  # the tablet is not locked out by the guesser
    assert limit.reserve("tablet", "carl") is None
    assert limit.reserve("tablet", "carl") is not None  # but its own address limit holds


def test_signing_out_revokes_only_that_token(deployment: Deployment) -> None:
    leaving, staying = Api(deployment.server.http, "carl"), Api(deployment.server.http, "carl")
    assert leaving.client.delete("/api/auth/token").status_code == 204
    gone = leaving.get("/api/me")
    assert gone.status_code == 401 and gone.json()["detail"]["code"] == "token_invalid"
    assert leaving.client.delete("/api/auth/token").status_code == 401
    assert staying.get("/api/me").status_code == 200
    assert httpx.delete(f"{deployment.server.http}/api/auth/token").status_code == 401


def test_sessions_are_paged_with_thousands_of_them(deployment: Deployment) -> None:
    person = deployment.ada.participant("Many Sessions")
    bulk_sessions(deployment, person["id"], 2000)
    first = deployment.ada.get("/api/sessions")
    total = int(first.headers["X-Total-Count"])
    ids = [s["id"] for s in first.json()]
    assert total >= 2000 and len(ids) == 50 and ids == sorted(ids, reverse=True)  # newest first
    assert len(first.content) < 60_000  # one page, not the centre's 2000 sessions
    following = re.fullmatch(r'<([^>]+)>; rel="next"', first.headers["Link"]).group(1)
    assert "offset=50" in following and "limit=50" in following
    second = httpx.get(following, headers=deployment.ada.client.headers).json()
    assert len(second) == 50 and max(s["id"] for s in second) < min(ids)
    last = deployment.ada.get("/api/sessions", params={"offset": total - 7, "limit": 100})
    assert len(last.json()) == 7 and "Link" not in last.headers
    for bad in ({"limit": 101}, {"limit": 0}, {"offset": -1}):
        assert deployment.ada.get("/api/sessions", params=bad).status_code == 422
    mine = deployment.carl.get("/api/sessions", params={"limit": 100})
    assert int(mine.headers["X-Total-Count"]) == len(mine.json()) < 100  # only the ones carl created
    assert deployment.bob.get("/api/sessions").headers["X-Total-Count"] == "0"


def test_game_options_are_the_ranges_the_games_accept(deployment: Deployment) -> None:
    person = deployment.ada.participant("Option Olga")
    offered = deployment.carl.get("/api/game-options").json()
    assert {o["name"] for o in offered["rhythm"]} == {"tempo_bpm", "gates", "rounds"}
    for game, options in offered.items():
        for o in options:
            for value, ok in (
                (o["minimum"], True),
                (o["maximum"], True),
                (o["default"], True),
                (o["minimum"] - 1, False),
                (o["maximum"] + 1, False),
            ):
                r = deployment.ada.post(
                    "/api/sessions", json={"game": game, "participants": [person["id"]], "options": {o["name"]: value}}
                )
                assert (r.status_code == 201) is ok, (game, o, value, r.text)
                if not ok:
                    assert r.json()["detail"]["code"].startswith("game.error.")
                else:
                    assert r.json()["options"] == {o["name"]: value}
                    deployment.ada.post(f"/api/sessions/{r.json()['id']}/end")


def test_notes_follow_the_participants_access_rules(deployment: Deployment) -> None:
    mine, other = deployment.ada.participant("Noted Nao"), deployment.ada.participant("Not Carl's Noriko")
    carl = _staff_id(deployment, "carl")
    assert deployment.ada.put(f"/api/staff/{carl}/participants/{mine['id']}").status_code == 204
    text = "<script>alert(1)</script> walked well\r\nsecond line"
    r = deployment.carl.post(f"/api/participants/{mine['id']}/notes", json={"text": text})
    assert r.status_code == 201
    note = r.json()
    assert note["text"] == "<script>alert(1)</script> walked well\nsecond line"  # stored as text, line ends as \n
    assert note["author_name"] == deployment.carl.get("/api/me").json()["display_name"]
    r = deployment.ada.post(f"/api/participants/{mine['id']}/notes", json={"text": "Admin's note"})
    assert r.status_code == 201
    assert [n["text"] for n in deployment.carl.get(f"/api/participants/{mine['id']}/notes").json()] == [
        "Admin's note",
        note["text"],
    ]  # newest first
    for who, pid in ((deployment.carl, other["id"]), (deployment.bob, mine["id"]), (deployment.carl, 999999)):
        assert who.get(f"/api/participants/{pid}/notes").status_code == 404
        assert who.post(f"/api/participants/{pid}/notes", json={"text": "sneaky"}).status_code == 404
    for bad in ("", "   \n ", "x" * 2001, "bell\x07"):
        r = deployment.carl.post(f"/api/participants/{mine['id']}/notes", json={"text": bad})
        assert r.status_code == 422 and r.json()["detail"]["code"] == "invalid_request"
    assert deployment.carl.post(f"/api/participants/{mine['id']}/notes", json={"text": "x" * 2000}).status_code == 201
    assert len(deployment.carl.get(f"/api/participants/{mine['id']}/notes", params={"limit": 2}).json()) == 2
    assert deployment.carl.get(f"/api/participants/{mine['id']}/notes", params={"limit": 101}).status_code == 422
    assert all(n["text"] != "sneaky" for n in deployment.ada.get(f"/api/participants/{other['id']}/notes").json())


def test_results_and_progress_carry_the_range_of_motion(deployment: Deployment) -> None:
    person = deployment.ada.participant("Moving Mika")
    session = deployment.ada.session([person["id"]])
    rom = {
        "left": {"theta2": [-3.0, 4.5], "theta3": [8.0, 120.5], "theta4": None},
        "right": {"theta2": [-2.0, 3.0], "theta3": [-119.0, -9.5], "theta4": [-20.0, -1.0]},
    }
    at = datetime(2026, 2, 1, 10, tzinfo=UTC)
    with session_factory(make_engine(deployment.database_url))() as db:
        for k, value in enumerate((rom, None)):
            record_result(
                db,
                ExerciseOutcome(
                    session_id=session["id"],
                    participant_id=person["id"],
                    template="arms_up",
                    dtw_score=50.0 + k,
                    pose_accuracy=0.5,
                    duration_s=3.0,
                    frames=90,
                    started_at=at,
                    ended_at=at + timedelta(minutes=k + 1),
                    range_of_motion=value,
                ),
            )
    results = deployment.ada.get(f"/api/participants/{person['id']}/results").json()
    assert [r["range_of_motion"] for r in results] == [rom, None]
    assert deployment.ada.get(f"/api/sessions/{session['id']}/results").json()[0]["range_of_motion"] == rom
    points = deployment.ada.get(f"/api/participants/{person['id']}/progress").json()[0]["points"]
    assert [p["range_of_motion"] for p in points] == [rom, None]
