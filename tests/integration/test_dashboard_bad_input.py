"""Bad input at the dashboard: wrong passwords (the API's rate limit, seen by the form), expired,
forged or signed-out sign-ins, a participant with thousands of sessions (pagination, thinned
charts, complete CSV), bad notes and bad game settings."""

from __future__ import annotations

import csv
import io
import re
import time

import httpx

from integration.dashboardkit import bulk_sessions, dashboard, staff_id
from integration.serverkit import PASSWORD, Deployment
from server.api.sign_in_limit import SignInLimit
from server.dashboard.participant_stats import MAX_POINTS


def test_wrong_passwords_are_refused_then_rate_limited(deployment: Deployment) -> None:
    server = deployment.fresh_server()  # its own limiter: other tests sign in from this address too
    try:
        client = dashboard(server.http)
        for _ in range(SignInLimit().failures):
            r = client.post("/dashboard/sign-in", data={"username": "carl", "password": "wrong password"})
            assert r.status_code == 401 and "not right" in r.text and "taiso_dashboard" not in client.cookies
        r = client.post("/dashboard/sign-in", data={"username": "carl", "password": PASSWORD})
        assert r.status_code == 429 and "wait one minute" in r.text and 1 <= int(r.headers["Retry-After"]) <= 60
        assert "taiso_dashboard" not in client.cookies
        # one limiter: the API refuses the same name too (the form and the API share it)
        api = httpx.post(f"{server.http}/api/auth/token", data={"username": "carl", "password": PASSWORD})
        assert api.status_code == 429
    finally:
        server.stop()


def test_signing_out_revokes_the_token_behind_the_cookie(deployment: Deployment) -> None:
    client = dashboard(deployment.server.http, "carl")
    token = client.cookies["taiso_dashboard"]
    bearer = {"Authorization": f"Bearer {token}"}
    assert httpx.get(f"{deployment.server.http}/api/me", headers=bearer).status_code == 200
    r = client.post("/dashboard/sign-out")
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in"
    assert "taiso_dashboard" not in client.cookies
    assert httpx.get(f"{deployment.server.http}/api/me", headers=bearer).status_code == 401
    copied = dashboard(deployment.server.http)  # someone who kept a copy of the cookie
    copied.cookies.set("taiso_dashboard", token, path="/dashboard")
    assert copied.get("/dashboard/participants").headers["location"] == "/dashboard/sign-in?expired=1"
    assert copied.post("/dashboard/sign-out").status_code == 303  # signing out twice is harmless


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
    pages = int(re.search(r"Page 1 of (\d+)", listing).group(1))  # the API's total, paged by the API
    assert pages >= count // 20
    last_list = ada.get("/dashboard/sessions", params={"page_no": pages}).text
    assert f"Page {pages} of {pages}" in last_list and '<td><a href="/dashboard/sessions/' in last_list
    beyond = ada.get("/dashboard/sessions", params={"page_no": pages + 5})
    assert beyond.status_code == 303 and beyond.headers["location"].endswith(f"?page_no={pages}")
    assert 'id="no-rom"' in first  # these rows were written without ranges of motion: said, not drawn
