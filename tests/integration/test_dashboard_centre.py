"""What a centre's staff met in issue 18 on the dashboard: `/` was a JSON 404, a new admin's first
page said "Nobody is assigned to you", template ids were shown raw, the rhythm game stored an
exercise, times were UTC, an ended session still showed its join codes and "Connecting…"."""

from __future__ import annotations

import re
from datetime import datetime, timedelta

import httpx

from integration.dashboardkit import dashboard
from integration.serverkit import Deployment, admin_cli


def test_the_root_address_leads_to_the_dashboard(deployment: Deployment) -> None:
    r = httpx.get(deployment.server.http + "/", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/dashboard/"


def test_a_new_admin_is_shown_the_first_steps(deployment: Deployment) -> None:
    assert admin_cli(deployment.database_url, "create-centre", "Empty Centre") == 0
    assert (
        admin_cli(
            deployment.database_url,
            "create-user",
            "--centre",
            "Empty Centre",
            "--username",
            "nia",
            "--role",
            "admin",
            "--password-env",
            "TAISO_TEST_PASSWORD",
        )
        == 0
    )
    for lang, words in (("en", "Getting started"), ("ja", "はじめに")):
        page = dashboard(deployment.server.http, "nia", lang=lang).get("/dashboard/participants").text
        assert 'id="first-steps"' in page and words in page and "/dashboard/devices" in page
        assert "Nobody is assigned" not in page
    carl = dashboard(deployment.server.http, "carl").get("/dashboard/participants").text
    assert 'id="first-steps"' not in carl  # a caregiver still gets the plain sentence


def test_template_titles_and_no_exercise_for_a_game(deployment: Deployment) -> None:
    person = deployment.ada.participant("Titled")
    for lang, title in (("en", "Arms forward"), ("ja", "前へならえ")):
        form = dashboard(deployment.server.http, "ada", lang=lang).get("/dashboard/sessions/new").text
        assert f'<option value="arms_forward">{title}</option>' in form
        assert 'class="exercise-only"' in form
    ada = dashboard(deployment.server.http, "ada", lang="ja")
    r = ada.post(
        "/dashboard/sessions", data={"game": "rhythm", "template": "arms_forward", "participant": str(person["id"])}
    )
    assert r.status_code == 303
    rhythm_id = int(r.headers["location"].partition("#")[0].rsplit("/", 1)[1])
    assert deployment.ada.get(f"/api/sessions/{rhythm_id}").json()["template"] is None
    exercise = deployment.ada.session([person["id"]], template="arms_forward")
    page = ada.get(f"/dashboard/sessions/{exercise['id']}").text
    assert "前へならえ" in page.split("</h1>")[0] and "arms_forward" not in page.split("</h1>")[0]
    assert "前へならえ" in ada.get("/dashboard/sessions").text


def test_times_are_shown_in_the_centres_time_zone(deployment: Deployment) -> None:
    server = deployment.fresh_server(time_zone="Asia/Tokyo")
    try:
        person = deployment.ada.participant("Tokyo time")
        session = deployment.ada.session([person["id"]])
        expires = datetime.fromisoformat(session["players"][0]["join_code_expires_at"])
        tokyo = (expires + timedelta(hours=9) - expires.utcoffset()).strftime("%Y-%m-%d %H:%M")
        page = dashboard(server.http, "ada").get(f"/dashboard/sessions/{session['id']}").text
        assert tokyo in page, re.findall(r"\d{4}-\d\d-\d\d \d\d:\d\d", page)
    finally:
        server.stop()


def test_an_ended_session_shows_its_summary_not_its_codes(deployment: Deployment) -> None:
    person = deployment.ada.participant("Finished")
    session = deployment.ada.session([person["id"]])
    code = session["players"][0]["join_code"]
    ada = dashboard(deployment.server.http, "ada")
    assert f'data-code="{code}"' in ada.get(f"/dashboard/sessions/{session['id']}").text
    assert ada.post(f"/dashboard/sessions/{session['id']}/end").status_code == 303
    page = ada.get(f"/dashboard/sessions/{session['id']}").text
    assert 'id="session-summary"' in page and "This session has ended" in page and "Finished" in page
    assert code not in page and "<svg" not in page and 'id="live-status"' not in page
    assert "live.js" not in page and "Connecting" not in page
