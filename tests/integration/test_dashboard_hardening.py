"""The dashboard under attack or trouble (issue 17): a database that refuses writes at sign-in, a
link from another site, integers beyond 64 bits in its URLs, and /healthz telling whether the
database answers."""

from __future__ import annotations

import re

import httpx
import pytest

from integration.dashboardkit import dashboard
from integration.serverkit import PASSWORD, Deployment
from server.db.engine import make_engine, session_factory

BIG = 2**64 + 1


def _read_only(url: str) -> str:
    """The same database, opened so that every write is refused (SQLite read-only mode; PostgreSQL
    read-only transactions)."""
    if url.startswith("sqlite:///"):
        return f"sqlite:///file:{url.removeprefix('sqlite:///')}?mode=ro&uri=true"
    return url + "?options=-c%20default_transaction_read_only%3Don"


@pytest.mark.parametrize("lang, sentence", [("en", "cannot reach its database"), ("ja", "データベース")])
def test_sign_in_while_the_database_refuses_writes_says_so(deployment: Deployment, lang: str, sentence: str) -> None:
    server = deployment.fresh_server(database_url=_read_only(deployment.database_url))
    try:
        client = dashboard(server.http, lang=lang)
        r = client.post("/dashboard/sign-in", data={"username": "carl", "password": PASSWORD})
        assert r.status_code == 503 and sentence in r.text and r.headers["retry-after"]
        assert "taiso_dashboard" not in client.cookies
        api = httpx.post(f"{server.http}/api/auth/token", data={"username": "carl", "password": PASSWORD}, timeout=60)
        assert api.status_code == 503 and api.json()["detail"]["code"] == "database_unavailable"
        assert httpx.get(f"{server.http}/healthz", timeout=60).json() == {"status": "ok", "database": "ok"}
    finally:
        server.stop()


def test_healthz_says_whether_the_database_answers(deployment: Deployment) -> None:
    server = deployment.fresh_server()
    try:
        r = httpx.get(f"{server.http}/healthz", timeout=60)
        assert r.status_code == 200 and r.json() == {"status": "ok", "database": "ok"}
        # the database goes away: a real driver connecting to a port nothing listens on
        server.app.state.sessions = session_factory(make_engine("postgresql://taiso@127.0.0.1:9/taiso"))
        r = httpx.get(f"{server.http}/healthz", timeout=30)
        assert r.status_code == 503 and r.json() == {"status": "degraded", "database": "unavailable"}
        assert r.headers["retry-after"] == "5"
    finally:
        server.stop()


def test_a_link_from_another_site_does_not_sign_out(deployment: Deployment) -> None:
    """The Strict cookie is not sent on a cross-site navigation; its absence must not delete it."""
    client = dashboard(deployment.server.http, "carl")
    token = client.cookies["taiso_dashboard"]
    bare = httpx.Client(base_url=deployment.server.http)  # what the browser sends for the link: no cookie
    r = bare.get(
        "/dashboard/participants?page_no=1", headers={"Sec-Fetch-Site": "cross-site", "Sec-Fetch-Mode": "navigate"}
    )
    assert r.status_code == 200 and "set-cookie" not in r.headers
    assert re.search(r'http-equiv="refresh" content="0; url=/dashboard/participants\?page_no=1"', r.text)
    r = bare.get("/dashboard/participants")  # no cookie and no cross-site hint: sign in, cookie left alone
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in" and "set-cookie" not in r.headers
    # the reload from the dashboard itself carries the cookie, which still works
    assert client.get("/dashboard/participants", headers={"Sec-Fetch-Site": "same-origin"}).status_code == 200
    assert client.cookies["taiso_dashboard"] == token
    ja = bare.get("/dashboard/participants", headers={"Sec-Fetch-Site": "cross-site", "Accept-Language": "ja"})
    assert "ダッシュボード" in ja.text


def test_a_cross_site_form_post_is_still_sent_to_sign_in(deployment: Deployment) -> None:
    bare = httpx.Client(base_url=deployment.server.http)
    r = bare.post("/dashboard/sign-out", headers={"Sec-Fetch-Site": "cross-site"})
    assert r.status_code == 303
    r = bare.post("/dashboard/participants/1/notes", data={"text": "x"}, headers={"Sec-Fetch-Site": "cross-site"})
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in"


@pytest.mark.parametrize(
    "path",
    [
        f"/dashboard/participants/{BIG}",
        f"/dashboard/participants/{BIG}/results.csv",
        f"/dashboard/participants/1?page_no={BIG}",
        f"/dashboard/sessions?page_no={BIG}",
        f"/dashboard/sessions/{BIG}",
    ],
)
def test_integers_beyond_64_bits_in_dashboard_urls_are_refused_not_crashed(deployment: Deployment, path: str) -> None:
    client = dashboard(deployment.server.http, "ada")
    r = client.get(path)
    assert r.status_code in (303, 404, 422), (path, r.status_code, r.text[:300])


def test_integers_beyond_64_bits_in_dashboard_forms_are_refused(deployment: Deployment) -> None:
    client = dashboard(deployment.server.http, "ada")
    person = deployment.ada.participant("Form Big")
    for path, data in (
        (f"/dashboard/manage/caregivers/{BIG}/participants", {"participant": str(person["id"])}),
        ("/dashboard/manage/caregivers/1/participants", {"participant": str(BIG)}),
        (f"/dashboard/sessions/{BIG}/players/0/code", {}),
        ("/dashboard/sessions", {"game": "exercise", "template": "pose1", "participant": str(BIG)}),
    ):
        r = client.post(path, data=data)
        assert r.status_code in (303, 404, 422), (path, r.status_code, r.text[:300])
