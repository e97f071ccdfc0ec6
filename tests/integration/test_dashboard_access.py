"""The dashboard's pages against a live server: each role sees only what the API lets it read
(even by guessing URLs), CSV export, staff pages, escaping of names, language choice."""

from __future__ import annotations

import csv
import io
import re

from integration.dashboardkit import dashboard, staff_id
from integration.serverkit import Deployment


def _assign(dep: Deployment, name: str) -> dict:
    person = dep.ada.participant(name)
    r = dep.ada.put(f"/api/staff/{staff_id(dep, 'carl')}/participants/{person['id']}")
    assert r.status_code == 204
    return person


def test_sign_in_sets_a_strict_cookie_and_leads_to_the_participants(deployment: Deployment) -> None:
    client = dashboard(deployment.server.http)
    r = client.post("/dashboard/sign-in", data={"username": "carl", "password": "correct horse battery"})
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/"
    cookie = r.headers["set-cookie"].lower()
    assert "httponly" in cookie and "samesite=strict" in cookie and "path=/dashboard" in cookie
    assert client.get("/dashboard/").headers["location"] == "/dashboard/participants"
    assert client.get("/dashboard/participants").status_code == 200


def test_caregiver_cannot_open_an_unassigned_participant_even_by_url(deployment: Deployment) -> None:
    mine = _assign(deployment, "Assigned Aiko")
    other = deployment.ada.participant("Unassigned Ube")
    carl = dashboard(deployment.server.http, "carl")
    listing = carl.get("/dashboard/participants").text
    assert "Assigned Aiko" in listing and "Unassigned Ube" not in listing
    assert carl.get(f"/dashboard/participants/{mine['id']}").status_code == 200
    assert carl.get(f"/dashboard/participants/{mine['id']}/results.csv").status_code == 200
    for path in (f"/dashboard/participants/{other['id']}", f"/dashboard/participants/{other['id']}/results.csv",
                 "/dashboard/participants/999999", "/dashboard/participants/999999/results.csv"):
        r = carl.get(path)
        assert r.status_code == 404, path
        assert "Unassigned Ube" not in r.text and "participant" in r.text.lower()
    # the same refusal from the API the pages read
    assert deployment.carl.get(f"/api/participants/{other['id']}/results").status_code == 404
    ada = dashboard(deployment.server.http, "ada")
    assert "Unassigned Ube" in ada.get("/dashboard/participants").text
    assert ada.get(f"/dashboard/participants/{other['id']}").status_code == 200


def test_another_centres_admin_sees_nothing(deployment: Deployment) -> None:
    ours = deployment.ada.participant("Sunrise only")
    session = deployment.ada.session([ours["id"]])
    bob = dashboard(deployment.server.http, "bob")
    assert "Sunrise only" not in bob.get("/dashboard/participants").text
    assert bob.get(f"/dashboard/participants/{ours['id']}").status_code == 404
    assert bob.get(f"/dashboard/participants/{ours['id']}/results.csv").status_code == 404
    assert bob.get(f"/dashboard/sessions/{session['id']}").status_code == 404


def test_caregiver_may_not_open_the_management_pages(deployment: Deployment) -> None:
    carl = dashboard(deployment.server.http, "carl")
    for path in ("/dashboard/manage/participants", "/dashboard/manage/caregivers"):
        assert carl.get(path).status_code == 403
    assert carl.post("/dashboard/manage/participants", data={"display_name": "Sneaky"}).status_code == 403
    assert "Sneaky" not in [p["display_name"] for p in deployment.ada.get("/api/participants").json()]
    assert carl.post(f"/dashboard/manage/caregivers/{staff_id(deployment, 'carl')}/participants",
                     data={"participant": "1"}).status_code == 403
    assert "/manage/" not in carl.get("/dashboard/participants").text  # not even offered


def test_a_participant_without_results(deployment: Deployment) -> None:
    person = _assign(deployment, "New Nobu")
    carl = dashboard(deployment.server.http, "carl")
    page = carl.get(f"/dashboard/participants/{person['id']}")
    assert page.status_code == 200
    assert 'id="no-results"' in page.text and 'id="dtw-chart"' not in page.text
    assert 'data-trend="unknown"' in page.text
    rows = list(csv.reader(io.StringIO(carl.get(f"/dashboard/participants/{person['id']}/results.csv").text)))
    assert rows == [["session_id", "template", "started_at", "ended_at", "dtw_score", "pose_accuracy",
                     "duration_s", "frames"]]


def test_names_with_markup_are_escaped_everywhere(deployment: Deployment) -> None:
    name = '<script>alert("x")</script><b>Bo</b> & co'
    person = _assign(deployment, name)
    ada = dashboard(deployment.server.http, "ada")
    r = ada.post("/dashboard/sessions", data={"game": "exercise", "template": "pose1",
                                              "participant": str(person["id"])})
    assert r.status_code == 303
    pages = [dashboard(deployment.server.http, "carl").get("/dashboard/participants").text,
             ada.get(f"/dashboard/participants/{person['id']}").text,
             ada.get("/dashboard/manage/participants").text, ada.get("/dashboard/manage/caregivers").text,
             ada.get("/dashboard/sessions").text, ada.get(r.headers["location"].split("#")[0]).text,
             ada.get("/dashboard/sessions/new").text]
    for text in pages:
        assert "<script>alert" not in text and "<b>Bo</b>" not in text
        assert "&lt;script&gt;alert(&#34;x&#34;)&lt;/script&gt;&lt;b&gt;Bo&lt;/b&gt; &amp; co" in text


def test_staff_create_a_session_and_see_its_codes(deployment: Deployment) -> None:
    person = _assign(deployment, "Player Pia")
    ada = dashboard(deployment.server.http, "ada")
    form = ada.get("/dashboard/sessions/new").text
    assert 'value="pose1"' in form and f'value="{person["id"]}"' in form
    assert ada.post("/dashboard/sessions", data={"game": "exercise", "template": "pose1"}).status_code == 422
    r = ada.post("/dashboard/sessions", data={"game": "exercise", "template": "pose1",
                                              "participant": str(person["id"])})
    assert r.status_code == 303
    path, _, fragment = r.headers["location"].partition("#")
    assert re.fullmatch(r"display=[\w%-]+", fragment)
    session_id = int(path.rsplit("/", 1)[1])
    api_view = deployment.ada.get(f"/api/sessions/{session_id}").json()
    code = api_view["players"][0]["join_code"]
    page = ada.get(path).text
    assert f'data-code="{code}"' in page and "<svg" in page and api_view["display_url"] in page
    assert ada.post(f"{path}/players/0/code").status_code == 303
    new_code = deployment.ada.get(f"/api/sessions/{session_id}").json()["players"][0]["join_code"]
    assert f'data-code="{new_code}"' in ada.get(path).text
    assert ada.post(f"{path}/end").status_code == 303
    assert deployment.ada.get(f"/api/sessions/{session_id}").json()["status"] == "ended"
    # a caregiver cannot start a session with someone not assigned to them
    other = deployment.ada.participant("Not Carl's")
    carl = dashboard(deployment.server.http, "carl")
    assert carl.post("/dashboard/sessions", data={"game": "exercise", "template": "pose1",
                                                  "participant": str(other["id"])}).status_code == 404
    assert carl.get(path).status_code == 404  # nor open a session someone else created


def test_admin_manages_participants_consent_caregivers_and_assignments(deployment: Deployment) -> None:
    ada = dashboard(deployment.server.http, "ada")
    assert ada.post("/dashboard/manage/participants", data={"display_name": "Consenting Chie",
                                                            "consent": "yes"}).status_code == 303
    assert ada.post("/dashboard/manage/participants", data={"display_name": "   "}).status_code == 422
    chie = next(p for p in deployment.ada.get("/api/participants").json() if p["display_name"] == "Consenting Chie")
    assert chie["consent"] is True and chie["consent_at"]
    assert ada.post(f"/dashboard/manage/participants/{chie['id']}/consent", data={"consent": "no"}).status_code == 303
    assert deployment.ada.get(f"/api/participants/{chie['id']}").json()["consent"] is False
    r = ada.post("/dashboard/manage/caregivers", data={"username": "cara", "display_name": "Cara",
                                                       "password": "long enough pw"})
    assert r.status_code == 303
    assert ada.post("/dashboard/manage/caregivers", data={"username": "cara", "display_name": "Again",
                                                          "password": "long enough pw"}).status_code == 409
    cara = staff_id(deployment, "cara")
    assert ada.post(f"/dashboard/manage/caregivers/{cara}/participants",
                    data={"participant": str(chie["id"])}).status_code == 303
    cara_page = dashboard(deployment.server.http, "cara", password="long enough pw")
    assert "Consenting Chie" in cara_page.get("/dashboard/participants").text
    assert ada.post(f"/dashboard/manage/caregivers/{cara}/participants/{chie['id']}/remove").status_code == 303
    assert cara_page.get(f"/dashboard/participants/{chie['id']}").status_code == 404


def test_language_from_the_browser_and_the_switch(deployment: Deployment) -> None:
    client = dashboard(deployment.server.http, lang="ja,en;q=0.5")
    assert "ログイン" in client.get("/dashboard/sign-in").text
    r = client.get("/dashboard/language/en", params={"back": "/dashboard/sign-in"})
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in"
    page = client.get("/dashboard/sign-in").text
    assert '<html lang="en">' in page and "Sign in" in page
    evil = client.get("/dashboard/language/ja", params={"back": "https://example.org/"})
    assert evil.headers["location"] == "/dashboard/"
