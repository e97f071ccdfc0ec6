"""What an attacker could do to the REST API (issue 17), each as a regression test on a live server:
parallel password guesses, rows read after an assignment ended, oversized integers, forged
forwarding headers, user-name probing, weak passwords, echoed secrets, headers and the docs."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from integration.dashboardkit import staff_id
from integration.serverkit import PASSWORD, Api, Deployment
from server.api.sign_in_limit import SignInLimit
from server.db.engine import make_engine, session_factory
from server.db.results import ExerciseOutcome, record_result

BIG = 2**64 + 1  # beyond any 64-bit integer
PG_BIG = 2**31  # beyond PostgreSQL's Integer columns


def test_parallel_wrong_passwords_are_checked_no_more_than_the_limit(deployment: Deployment) -> None:
    server = deployment.fresh_server()  # its own limiter
    try:

        def guess(k: int) -> int:
            with httpx.Client(base_url=server.http, timeout=60) as client:
                return client.post("/api/auth/token", data={"username": "carl", "password": f"guess {k}"}).status_code

        with ThreadPoolExecutor(30) as pool:
            answers = list(pool.map(guess, range(60)))
        assert answers.count(401) == SignInLimit().failures, answers  # checked: exactly the limit
        assert answers.count(429) == 60 - SignInLimit().failures
    finally:
        server.stop()


def _result(dep: Deployment, session_id: int, participant_id: int, dtw: float = 42.0) -> None:
    from datetime import UTC, datetime, timedelta

    at = datetime(2026, 3, 1, 10, tzinfo=UTC)
    with session_factory(make_engine(dep.database_url))() as db:
        record_result(
            db,
            ExerciseOutcome(
                session_id=session_id,
                participant_id=participant_id,
                template="pose1",
                dtw_score=dtw,
                pose_accuracy=0.5,
                duration_s=3.0,
                frames=90,
                started_at=at,
                ended_at=at + timedelta(seconds=3),
            ),
        )


def test_an_unassigned_caregiver_loses_the_participant_in_their_own_sessions(deployment: Deployment) -> None:
    """Access is checked at every read: the session carl created stays his, but what it holds of a
    participant no longer assigned to him does not (results, player slot, join code)."""
    ada, carl = deployment.ada, deployment.carl
    kept, dropped = ada.participant("Kept Kaori"), ada.participant("Dropped Daichi")
    carl_id = staff_id(deployment, "carl")
    for person in (kept, dropped):
        assert ada.put(f"/api/staff/{carl_id}/participants/{person['id']}").status_code == 204
    session = carl.session([kept["id"], dropped["id"]])
    for person, dtw in ((kept, 40.0), (dropped, 60.0)):
        _result(deployment, session["id"], person["id"], dtw)
    slot_of = {p["participant_id"]: p["slot"] for p in session["players"]}
    assert len(carl.get(f"/api/sessions/{session['id']}/results").json()) == 2
    assert ada.client.delete(f"/api/staff/{carl_id}/participants/{dropped['id']}").status_code == 204

    results = carl.get(f"/api/sessions/{session['id']}/results").json()
    assert [r["participant_id"] for r in results] == [kept["id"]]
    shown = carl.get(f"/api/sessions/{session['id']}").json()
    assert [p["participant_id"] for p in shown["players"]] == [kept["id"]]
    assert "Dropped Daichi" not in carl.get(f"/api/sessions/{session['id']}").text
    assert "Dropped Daichi" not in carl.get("/api/sessions").text
    r = carl.post(f"/api/sessions/{session['id']}/players/{slot_of[dropped['id']]}/code")
    assert r.status_code == 404 and r.json()["detail"]["code"] == "player_not_found"
    assert carl.post(f"/api/sessions/{session['id']}/players/{slot_of[kept['id']]}/code").status_code == 200
    ended = carl.post(f"/api/sessions/{session['id']}/end")
    assert [p["participant_id"] for p in ended.json()["players"]] == [kept["id"]]
    summary = carl.get(f"/api/sessions/{session['id']}/summary").json()
    assert summary["players"] == 1 and summary["exercises"] == 1 and summary["mean_dtw"] == 40.0
    # the admin still sees everything of the centre's session
    assert ada.get(f"/api/sessions/{session['id']}/summary").json()["mean_dtw"] == 50.0
    assert len(ada.get(f"/api/sessions/{session['id']}/results").json()) == 2
    assert len(ada.get(f"/api/sessions/{session['id']}").json()["players"]) == 2


def test_the_access_matrix_holds_for_every_reader(deployment: Deployment) -> None:
    """Every readable path × every role: other centres 404, unassigned caregivers 404, the owners 200."""
    ada, carl, bob = deployment.ada, deployment.carl, deployment.bob
    carl_id = staff_id(deployment, "carl")
    assigned, unassigned = ada.participant("Matrix Mine"), ada.participant("Matrix Not Mine")
    ada.put(f"/api/staff/{carl_id}/participants/{assigned['id']}")
    theirs = bob.participant("Matrix Harbour")
    admin_session = ada.session([assigned["id"], unassigned["id"]])
    carl_session = carl.session([assigned["id"]])
    bob_session = bob.session([theirs["id"]])
    participant_paths = ["", "/results", "/progress", "/notes", "/boccia-throws", "/sessions"]
    session_paths = ["", "/results", "/boccia", "/summary"]

    def status(who: Api, path: str) -> int:
        return who.get(path).status_code

    expected: dict[tuple[str, str], int] = {}
    for suffix in participant_paths:
        for who, pid, code in (
            ("ada", assigned, 200),
            ("ada", unassigned, 200),
            ("ada", theirs, 404),
            ("carl", assigned, 200),
            ("carl", unassigned, 404),
            ("carl", theirs, 404),
            ("bob", assigned, 404),
            ("bob", theirs, 200),
        ):
            expected[(who, f"/api/participants/{pid['id']}{suffix}")] = code
    for suffix in session_paths:
        for who, sess, code in (
            ("ada", admin_session, 200),
            ("ada", carl_session, 200),
            ("ada", bob_session, 404),
            ("carl", admin_session, 404),
            ("carl", carl_session, 200),
            ("carl", bob_session, 404),
            ("bob", admin_session, 404),
            ("bob", carl_session, 404),
            ("bob", bob_session, 200),
        ):
            # a session without a summary answers 404 summary_not_found even to its owner
            expected[(who, f"/api/sessions/{sess['id']}{suffix}")] = 404 if suffix == "/summary" else code
    clients = {"ada": ada, "carl": carl, "bob": bob}
    got = {key: status(clients[key[0]], key[1]) for key in expected}
    wrong = {key: (got[key], want) for key, want in expected.items() if got[key] != want}
    assert not wrong
    # and what one may list never holds another's rows
    assert theirs["id"] not in [p["id"] for p in ada.get("/api/participants").json()]
    assert unassigned["id"] not in [p["id"] for p in carl.get("/api/participants").json()]
    assert {s["id"] for s in bob.get("/api/sessions", params={"limit": 100}).json()} >= {bob_session["id"]}
    assert not {admin_session["id"], carl_session["id"]} & {
        s["id"] for s in bob.get("/api/sessions", params={"limit": 100}).json()
    }


@pytest.mark.parametrize(
    "path",
    [
        f"/api/participants/{BIG}",
        f"/api/participants/{BIG}/results",
        f"/api/participants/{BIG}/notes",
        f"/api/sessions/{BIG}",
        f"/api/sessions/{BIG}/results",
        f"/api/sessions/1/players/{BIG}/code",
        f"/api/participants/{BIG}/sessions",
        f"/api/staff/{BIG}/participants",
    ],
)
def test_integers_beyond_64_bits_in_paths_are_refused_not_crashed(deployment: Deployment, path: str) -> None:
    method = "POST" if path.endswith("/code") else "GET"
    r = deployment.ada.client.request(method, path)
    assert r.status_code in (404, 422), (path, r.status_code, r.text)
    assert r.json()["detail"]["code"]


def test_integers_beyond_64_bits_in_queries_and_bodies_are_refused(deployment: Deployment) -> None:
    ada = deployment.ada
    person = ada.participant("Big Numbers")
    for params in ({"offset": BIG}, {"limit": BIG}, {"offset": 2**63}, {"offset": PG_BIG}):
        r = ada.get("/api/sessions", params=params)
        assert r.status_code == 422, (params, r.text)
        assert ada.get(f"/api/participants/{person['id']}/notes", params=params).status_code == 422
    for body in (
        {"template": "pose1", "participants": [BIG]},
        {"template": "pose1", "participants": [person["id"]], "seed": BIG},
        {"template": "pose1", "participants": [person["id"]], "seed": PG_BIG},
        {"template": "pose1", "participants": [PG_BIG]},
    ):
        r = ada.post("/api/sessions", json=body)
        assert r.status_code in (404, 422), (body, r.text)
    assert ada.put(f"/api/staff/{BIG}/participants/{person['id']}").status_code in (404, 422)
    assert ada.put(f"/api/staff/1/participants/{BIG}").status_code in (404, 422)
    for path in (f"/api/participants/{PG_BIG}", f"/api/sessions/{PG_BIG}", f"/api/staff/{PG_BIG}/participants"):
        assert ada.get(path).status_code in (404, 422), path


def test_the_password_never_comes_back_in_an_error(deployment: Deployment) -> None:
    for secret in ("hunter2", "h" * 300, 12345678901):  # too short, too long, not a string: each refused
        r = deployment.ada.post(
            "/api/staff", json={"username": "newbie", "display_name": "N", "password": secret, "role": "caregiver"}
        )
        assert r.status_code == 422 and str(secret) not in r.text, r.text
        assert [e["loc"] for e in r.json()["detail"]["errors"]] == [["body", "password"]]
    r = deployment.ada.post("/api/auth/token", data={"username": "ada"})  # the form without its password
    assert r.status_code == 422 and "ada" not in r.text


def test_a_user_name_no_account_can_have_is_refused_not_a_server_error(deployment: Deployment) -> None:
    """The REST fuzzer's find: a NUL in the user name was a 500 on PostgreSQL (its text cannot hold one)."""
    with httpx.Client(base_url=deployment.server.http) as client:
        for name in ("w7\x13\x04\x00h", "ada\x00", "\x00"):
            r = client.post("/api/auth/token", data={"username": name, "password": PASSWORD})
            assert r.status_code == 401 and r.json()["detail"]["code"] == "login_failed", (name, r.text)


@pytest.mark.parametrize("password", ["12345678", "passw0rd", "Password1", "qwertyuiop", "short"])
def test_common_and_short_passwords_are_refused(deployment: Deployment, password: str) -> None:
    r = deployment.ada.post(
        "/api/staff",
        json={
            "username": f"weak{len(password)}{password[:2]}",
            "display_name": "Weak",
            "password": password,
            "role": "caregiver",
        },
    )
    assert r.status_code == 422 and r.json()["detail"]["code"] == "invalid_request"
    (error,) = r.json()["detail"]["errors"]
    assert error["loc"] == ["body", "password"] and "input" not in error and password not in error["msg"]


def test_a_strong_password_is_accepted(deployment: Deployment) -> None:
    r = deployment.ada.post(
        "/api/staff",
        json={
            "username": "strong1",
            "display_name": "Strong",
            "password": "blue kettle on the hill",
            "role": "caregiver",
        },
    )
    assert r.status_code == 201, r.text
    assert Api(deployment.server.http, "strong1", "blue kettle on the hill").get("/api/me").status_code == 200


def test_the_docs_are_closed_by_default(deployment: Deployment) -> None:
    for path in ("/docs", "/redoc", "/openapi.json"):
        assert httpx.get(deployment.server.http + path).status_code == 404
        assert deployment.ada.get(path).status_code == 404
    server = deployment.fresh_server(api_docs=True)
    try:
        assert httpx.get(server.http + "/docs", timeout=60).status_code == 200
        assert "/api/sessions" in httpx.get(server.http + "/openapi.json", timeout=60).json()["paths"]
    finally:
        server.stop()


def test_unauthenticated_requests_get_the_documented_error_shape(deployment: Deployment) -> None:
    r = httpx.get(f"{deployment.server.http}/api/participants")
    assert r.status_code == 401 and r.json()["detail"]["code"] == "token_invalid"
    assert r.headers["www-authenticate"] == "Bearer"


def test_no_server_banner_and_security_headers(deployment: Deployment) -> None:
    for path in ("/api/me", "/healthz", "/dashboard/sign-in", "/capture"):
        r = deployment.ada.get(path)
        assert "server" not in r.headers, path
        assert r.headers["x-content-type-options"] == "nosniff"
        assert r.headers["x-frame-options"] == "DENY"
        assert "frame-ancestors 'none'" in r.headers["content-security-policy"]
        assert r.headers["referrer-policy"] == "no-referrer"
        assert "strict-transport-security" not in r.headers  # plain http on loopback
    assert deployment.ada.get("/capture").headers["permissions-policy"].startswith("camera=(self)")
    assert deployment.ada.get("/dashboard/sign-in").headers["permissions-policy"].startswith("camera=()")
    assert "script-src 'self'" in deployment.ada.get("/dashboard/sign-in").headers["content-security-policy"]


def test_forwarded_for_is_ignored_unless_a_proxy_is_trusted(deployment: Deployment) -> None:
    """Without TAISO_TRUSTED_PROXIES, a forged X-Forwarded-For does not give fresh addresses to the limiter."""
    server = deployment.fresh_server()
    try:
        client = httpx.Client(base_url=server.http, timeout=60)
        for k in range(SignInLimit().failures):
            r = client.post(
                "/api/auth/token",
                data={"username": f"fwd{k}", "password": "x"},
                headers={"X-Forwarded-For": f"203.0.113.{k}"},
            )
            assert r.status_code == 401
        r = client.post(
            "/api/auth/token",
            data={"username": "ada", "password": PASSWORD},
            headers={"X-Forwarded-For": "203.0.113.99"},
        )
        assert r.status_code == 429
    finally:
        server.stop()
    proxied = deployment.fresh_server(trusted_proxies="127.0.0.1")
    try:
        client = httpx.Client(base_url=proxied.http, timeout=60)
        for k in range(SignInLimit().failures):
            r = client.post(
                "/api/auth/token",
                data={"username": f"fwd{k}", "password": "x"},
                headers={"X-Forwarded-For": "203.0.113.7"},
            )
            assert r.status_code == 401
        r = client.post(
            "/api/auth/token",
            data={"username": "ada", "password": PASSWORD},
            headers={"X-Forwarded-For": "203.0.113.8"},
        )
        assert r.status_code == 200  # behind the trusted proxy, another tablet is another address
    finally:
        proxied.stop()


def test_user_names_of_other_centres_cannot_be_probed(deployment: Deployment) -> None:
    """Names are unique per centre: another centre's admin gets the same answer for a name used in
    Sunrise as for a free one, and each account signs in with its own password."""
    bob, ada = deployment.bob, deployment.ada
    theirs = "harbour carl's own pass"
    r = bob.post(
        "/api/staff", json={"username": "carl", "display_name": "Harbour Carl", "password": theirs, "role": "caregiver"}
    )
    assert r.status_code == 201, r.text  # "carl" exists in Sunrise: not told
    again = ada.post(
        "/api/staff", json={"username": "carl", "display_name": "Carl", "password": theirs, "role": "caregiver"}
    )
    assert again.status_code == 409 and again.json()["detail"]["code"] == "username_taken"  # own centre only
    sunrise, harbour = Api(deployment.server.http, "carl"), Api(deployment.server.http, "carl", theirs)
    assert sunrise.get("/api/me").json()["centre_id"] == ada.get("/api/me").json()["centre_id"]
    assert harbour.get("/api/me").json()["centre_id"] == bob.get("/api/me").json()["centre_id"]
    assert harbour.get("/api/me").json()["display_name"] == "Harbour Carl"


def test_every_time_is_utc_with_a_z_on_create_and_on_read(deployment: Deployment) -> None:
    ada = deployment.ada
    person = ada.participant("Zulu Time")
    created = ada.session([person["id"]])
    read = ada.get(f"/api/sessions/{created['id']}").json()
    note = ada.post(f"/api/participants/{person['id']}/notes", json={"text": "on time"}).json()
    _result(deployment, created["id"], person["id"])
    times = [
        created["created_at"],
        read["created_at"],
        read["players"][0]["join_code_expires_at"],
        created["players"][0]["join_code_expires_at"],
        person["consent_at"],
        ada.get(f"/api/participants/{person['id']}").json()["consent_at"],
        note["created_at"],
        ada.get(f"/api/participants/{person['id']}/notes").json()[0]["created_at"],
        ada.get(f"/api/sessions/{created['id']}/results").json()[0]["ended_at"],
        ada.get(f"/api/participants/{person['id']}/sessions").json()["sessions"][0]["created_at"],
    ]
    assert all(t.endswith("Z") for t in times), times
