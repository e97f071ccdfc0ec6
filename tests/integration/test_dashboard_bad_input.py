"""Bad input at the dashboard: wrong passwords (rate limit), expired or forged sign-ins, a
participant with thousands of sessions (pagination, thinned charts, complete CSV)."""

from __future__ import annotations

import csv
import io
import re
import time

from integration.dashboardkit import bulk_sessions, dashboard, staff_id
from integration.serverkit import PASSWORD, Deployment
from server.dashboard.participant_stats import MAX_POINTS
from server.dashboard.sign_in_limit import SignInLimit


def test_wrong_passwords_are_refused_then_rate_limited(deployment: Deployment) -> None:
    server = deployment.fresh_server()  # its own limiter: other tests sign in from this address too
    try:
        client = dashboard(server.http)
        for _ in range(SignInLimit().failures):
            r = client.post("/dashboard/sign-in", data={"username": "carl", "password": "wrong password"})
            assert r.status_code == 401 and "not right" in r.text and "taiso_dashboard" not in client.cookies
        r = client.post("/dashboard/sign-in", data={"username": "carl", "password": PASSWORD})
        assert r.status_code == 429 and "wait one minute" in r.text
        assert "taiso_dashboard" not in client.cookies
        assert client.post("/dashboard/sign-in", data={"username": "", "password": ""}).status_code == 429
    finally:
        server.stop()


def test_limit_forgets_refusals_after_its_window() -> None:
    now = [0.0]
    limit = SignInLimit(failures=2, window_s=60.0, clock=lambda: now[0])
    limit.failed("a")
    limit.failed("a")
    assert limit.blocked("a") and not limit.blocked("b")
    now[0] = 61.0
    assert not limit.blocked("a")


def test_an_expired_sign_in_leads_back_to_the_sign_in_page(deployment: Deployment) -> None:
    server = deployment.fresh_server(token_ttl_s=1.0)
    try:
        client = dashboard(server.http, "carl")
        assert client.get("/dashboard/participants").status_code == 200
        time.sleep(1.5)
        r = client.get("/dashboard/participants")
        assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in?expired=1"
        assert "taiso_dashboard" not in client.cookies  # the stale cookie is cleared
        assert "signed out because some time has passed" in client.get(r.headers["location"]).text
    finally:
        server.stop()


def test_no_or_forged_cookie(deployment: Deployment) -> None:
    anonymous = dashboard(deployment.server.http)
    for path in ("/dashboard/participants", "/dashboard/participants/1/results.csv", "/dashboard/sessions/new"):
        r = anonymous.get(path)
        assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in", path
    assert anonymous.post("/dashboard/manage/participants", data={"display_name": "X"}).status_code == 303
    anonymous.cookies.set("taiso_dashboard", "forged-token", path="/dashboard")
    assert anonymous.get("/dashboard/participants").headers["location"] == "/dashboard/sign-in?expired=1"
    assert anonymous.post("/dashboard/sign-in", data={"username": "carl"}).status_code == 400


def test_thousands_of_sessions_are_paged_and_thinned(deployment: Deployment) -> None:
    count = 2000
    person = deployment.ada.participant("Busy Bee")
    bulk_sessions(deployment, person["id"], count)
    carl_id = staff_id(deployment, "carl")
    assert deployment.ada.put(f"/api/staff/{carl_id}/participants/{person['id']}").status_code == 204
    carl = dashboard(deployment.server.http, "carl")
    first = carl.get(f"/dashboard/participants/{person['id']}").text
    assert len(re.findall(r"<tr data-session=", first)) == 10
    assert "Page 1 of 200" in first
    points = re.findall(r'class="point" data-time="([^"]+)"', first)
    assert 0 < len(points) <= MAX_POINTS
    last = carl.get(f"/dashboard/participants/{person['id']}", params={"page_no": 200}).text
    assert "Page 200 of 200" in last and len(re.findall(r"<tr data-session=", last)) == 10
    beyond = carl.get(f"/dashboard/participants/{person['id']}", params={"page_no": 999})
    assert beyond.status_code == 303 and beyond.headers["location"].endswith("?page_no=200")
    newest = re.findall(r'<tr data-session="(\d+)"', first)
    oldest = re.findall(r'<tr data-session="(\d+)"', last)
    assert max(map(int, newest)) < min(map(int, oldest))  # bulk rows: a higher id is an older day
    rows = list(csv.DictReader(io.StringIO(carl.get(f"/dashboard/participants/{person['id']}/results.csv").text)))
    assert len(rows) == count
    assert {float(r["dtw_score"]) for r in rows} == {10.0 + k for k in range(7)}
    ada = dashboard(deployment.server.http, "ada")
    listing = ada.get("/dashboard/sessions").text
    assert len(re.findall(r'<td><a href="/dashboard/sessions/\d+">', listing)) == 20 and "Page 1 of" in listing
