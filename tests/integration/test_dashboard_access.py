"""The dashboard's pages against a live server: each role sees only what the API lets it read
(even by guessing URLs), CSV export, notes, staff pages with game settings, escaping of names and
notes, language choice."""

from __future__ import annotations

import csv
import io
import re
from datetime import UTC, datetime, timedelta

from integration.dashboardkit import dashboard, staff_id
from integration.serverkit import Deployment
from server.db.engine import make_engine, session_factory
from server.db.results import ExerciseOutcome, record_result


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
    for path in (
        f"/dashboard/participants/{other['id']}",
        f"/dashboard/participants/{other['id']}/results.csv",
        "/dashboard/participants/999999",
        "/dashboard/participants/999999/results.csv",
    ):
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
    assert (
        carl.post(
            f"/dashboard/manage/caregivers/{staff_id(deployment, 'carl')}/participants", data={"participant": "1"}
        ).status_code
        == 403
    )
    assert "/manage/" not in carl.get("/dashboard/participants").text  # not even offered


def test_a_participant_without_results(deployment: Deployment) -> None:
    person = _assign(deployment, "New Nobu")
    carl = dashboard(deployment.server.http, "carl")
    page = carl.get(f"/dashboard/participants/{person['id']}")
    assert page.status_code == 200
    assert 'id="no-results"' in page.text and 'id="dtw-chart"' not in page.text
    assert 'data-trend="unknown"' in page.text and 'id="rom-left"' not in page.text and 'id="no-notes"' in page.text
    rows = list(csv.reader(io.StringIO(carl.get(f"/dashboard/participants/{person['id']}/results.csv").text)))
    assert rows == [
        [
            "session_id",
            "template",
            "started_at",
            "ended_at",
            "dtw_score",
            "pose_accuracy",
            "duration_s",
            "frames",
            "movement_match",
            *(f"{arm}_theta{k}_{b}" for arm in ("left", "right") for k in (2, 3, 4) for b in ("min", "max")),
        ]
    ]


def test_range_of_motion_chart_table_and_csv(deployment: Deployment) -> None:
    person = _assign(deployment, "Ranged Rin")
    session = deployment.ada.session([person["id"]], template="arms_up")
    start = datetime(2026, 3, 2, 10, tzinfo=UTC)
    with session_factory(make_engine(deployment.database_url))() as db:
        for k, (hi, right_seen) in enumerate(((60.0, True), (90.0, False), (120.0, True))):
            right = (
                {"theta2": [-1.0, 2.0], "theta3": [-hi, -5.0], "theta4": None}
                if right_seen
                else dict.fromkeys(("theta2", "theta3", "theta4"))
            )
            rom = {"left": {"theta2": [-2.0, 3.0], "theta3": [5.0, hi], "theta4": [1.0, 9.0]}, "right": right}
            at = start + timedelta(days=7 * k)
            record_result(
                db,
                ExerciseOutcome(
                    session_id=session["id"],
                    participant_id=person["id"],
                    template="arms_up",
                    dtw_score=80.0 - k,
                    pose_accuracy=0.9,
                    duration_s=3.0,
                    frames=90,
                    started_at=at,
                    ended_at=at,
                    range_of_motion=rom,
                ),
            )
    # one session, so one point per angle: the widest of its exercises' best repetitions (here: the last, DTW 78)
    page = dashboard(deployment.server.http, "carl").get(f"/dashboard/participants/{person['id']}").text
    assert 'id="rom-left"' in page and 'id="rom-right"' in page
    left = re.search(r'<svg id="rom-left".*?</svg>', page, re.S).group(0)
    assert re.findall(r'data-series="([^"]+)"', left) == ["θ2 swing forward", "θ3 raise sideways", "θ4 bend the elbow"]
    assert re.findall(r'data-value="([\d.]+)"', left) == ["5.0000", "115.0000", "8.0000"]
    assert "5° to 120° (115°)" in page  # the table, the charts' text alternative
    rows = list(
        csv.DictReader(
            io.StringIO(
                dashboard(deployment.server.http, "carl")
                .get(f"/dashboard/participants/{person['id']}/results.csv")
                .text
            )
        )
    )
    assert [r["left_theta3_max"] for r in rows] == ["60.0", "90.0", "120.0"]
    assert [r["right_theta3_min"] for r in rows] == ["-60.0", "", "-120.0"] and rows[0]["right_theta4_min"] == ""


def test_notes_on_the_participant_page(deployment: Deployment) -> None:
    mine = _assign(deployment, "Noted Nana")
    other = deployment.ada.participant("Unnoted Umi")
    carl = dashboard(deployment.server.http, "carl")
    text = '<img src=x onerror="alert(1)"> slept badly & tired\nsecond line'
    r = carl.post(f"/dashboard/participants/{mine['id']}/notes", data={"text": text})
    assert r.status_code == 303 and r.headers["location"] == f"/dashboard/participants/{mine['id']}#notes"
    page = carl.get(f"/dashboard/participants/{mine['id']}").text
    assert "<img src=x" not in page
    assert "&lt;img src=x onerror=&#34;alert(1)&#34;&gt; slept badly &amp; tired\nsecond line" in page
    blank = carl.post(f"/dashboard/participants/{mine['id']}/notes", data={"text": "   "})
    assert blank.status_code == 422 and "Please write the note first." in blank.text
    long = carl.post(f"/dashboard/participants/{mine['id']}/notes", data={"text": "y" * 2001})
    assert long.status_code == 422 and "up to 2000 characters" in long.text and "y" * 2001 in long.text  # kept
    assert len(deployment.carl.get(f"/api/participants/{mine['id']}/notes").json()) == 1
    # not for someone else's participant, nor another centre's admin, nor without the sign-in cookie
    assert carl.post(f"/dashboard/participants/{other['id']}/notes", data={"text": "hi"}).status_code == 404
    bob = dashboard(deployment.server.http, "bob")
    assert bob.post(f"/dashboard/participants/{mine['id']}/notes", data={"text": "hi"}).status_code == 404
    cross_site = dashboard(deployment.server.http)  # a form on another site: SameSite=Strict sends no cookie
    r = cross_site.post(f"/dashboard/participants/{mine['id']}/notes", data={"text": "forged"})
    assert r.status_code == 303 and r.headers["location"] == "/dashboard/sign-in"
    assert [n["text"] for n in deployment.ada.get(f"/api/participants/{mine['id']}/notes").json()] == [text]
    ja = dashboard(deployment.server.http, "carl", lang="ja")
    assert (
        "メモを書いてから保存してください。"
        in ja.post(f"/dashboard/participants/{mine['id']}/notes", data={"text": ""}).text
    )


def test_game_settings_in_the_session_form(deployment: Deployment) -> None:
    person = _assign(deployment, "Tempo Taro")
    ada = dashboard(deployment.server.http, "ada")
    form = ada.get("/dashboard/sessions/new").text
    assert 'name="rhythm.tempo_bpm"' in form and 'min="30" max="120"' in form
    assert "From 30 to 120 (standard: 60)" in form
    assert 'name="whack_a_mole.moles"' in form and 'min="1" max="100"' in form
    base = {"game": "rhythm", "participant": str(person["id"])}
    r = ada.post(
        "/dashboard/sessions",
        data={**base, "rhythm.tempo_bpm": "55", "rhythm.gates": "12", "whack_a_mole.moles": "abc"},
    )  # another game's field: not sent
    assert r.status_code == 303
    session_id = int(r.headers["location"].split("#")[0].rsplit("/", 1)[1])
    assert deployment.ada.get(f"/api/sessions/{session_id}").json()["options"] == {"tempo_bpm": 55.0, "gates": 12}
    assert "Tempo (beats per minute) 55, Gates per round 12" in ada.get(f"/dashboard/sessions/{session_id}").text
    too_fast = ada.post("/dashboard/sessions", data={**base, "rhythm.tempo_bpm": "300"})
    assert too_fast.status_code == 422
    assert "Tempo (beats per minute): please enter a number from 30 to 120." in too_fast.text
    assert 'value="300"' in too_fast.text and '<option value="rhythm" selected>' in too_fast.text  # kept
    ja = dashboard(deployment.server.http, "ada", lang="ja")
    text = ja.post("/dashboard/sessions", data={**base, "rhythm.rounds": "0"}).text
    assert "ラウンド数：1 から 20 までの数を入力してください。" in text
    nan = ada.post("/dashboard/sessions", data={**base, "rhythm.tempo_bpm": "nan"})
    assert nan.status_code == 422 and "from 30 to 120" in nan.text
    for bad in ({"rhythm.gates": "2.5"}, {"rhythm.gates": "many"}, {"rhythm.gates": "inf"}):
        r = ada.post("/dashboard/sessions", data={**base, **bad})
        assert r.status_code == 422 and "Gates per round: please enter a number from 1 to 200." in r.text
    plain = ada.post(
        "/dashboard/sessions",
        data={"game": "exercise", "template": "pose1", "participant": str(person["id"]), "rhythm.tempo_bpm": "50"},
    )
    assert plain.status_code == 303  # settings of a game not chosen are ignored


def test_names_with_markup_are_escaped_everywhere(deployment: Deployment) -> None:
    name = '<script>alert("x")</script><b>Bo</b> & co'
    person = _assign(deployment, name)
    ada = dashboard(deployment.server.http, "ada")
    r = ada.post(
        "/dashboard/sessions", data={"game": "exercise", "template": "pose1", "participant": str(person["id"])}
    )
    assert r.status_code == 303
    pages = [
        dashboard(deployment.server.http, "carl").get("/dashboard/participants").text,
        ada.get(f"/dashboard/participants/{person['id']}").text,
        ada.get("/dashboard/manage/participants").text,
        ada.get("/dashboard/manage/caregivers").text,
        ada.get("/dashboard/sessions").text,
        ada.get(r.headers["location"].split("#")[0]).text,
        ada.get("/dashboard/sessions/new").text,
    ]
    for text in pages:
        assert "<script>alert" not in text and "<b>Bo</b>" not in text
        assert "&lt;script&gt;alert(&#34;x&#34;)&lt;/script&gt;&lt;b&gt;Bo&lt;/b&gt; &amp; co" in text


def test_staff_create_a_session_and_see_its_codes(deployment: Deployment) -> None:
    person = _assign(deployment, "Player Pia")
    ada = dashboard(deployment.server.http, "ada")
    form = ada.get("/dashboard/sessions/new").text
    assert 'value="pose1"' in form and f'value="{person["id"]}"' in form
    assert ada.post("/dashboard/sessions", data={"game": "exercise", "template": "pose1"}).status_code == 422
    r = ada.post(
        "/dashboard/sessions", data={"game": "exercise", "template": "pose1", "participant": str(person["id"])}
    )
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
    assert (
        carl.post(
            "/dashboard/sessions", data={"game": "exercise", "template": "pose1", "participant": str(other["id"])}
        ).status_code
        == 404
    )
    assert carl.get(path).status_code == 404  # nor open a session someone else created


def test_admin_manages_participants_consent_caregivers_and_assignments(deployment: Deployment) -> None:
    ada = dashboard(deployment.server.http, "ada")
    assert (
        ada.post(
            "/dashboard/manage/participants", data={"display_name": "Consenting Chie", "consent": "yes"}
        ).status_code
        == 303
    )
    assert ada.post("/dashboard/manage/participants", data={"display_name": "   "}).status_code == 422
    chie = next(p for p in deployment.ada.get("/api/participants").json() if p["display_name"] == "Consenting Chie")
    assert chie["consent"] is True and chie["consent_at"]
    assert ada.post(f"/dashboard/manage/participants/{chie['id']}/consent", data={"consent": "no"}).status_code == 303
    assert deployment.ada.get(f"/api/participants/{chie['id']}").json()["consent"] is False
    r = ada.post(
        "/dashboard/manage/caregivers", data={"username": "cara", "display_name": "Cara", "password": "long enough pw"}
    )
    assert r.status_code == 303
    assert (
        ada.post(
            "/dashboard/manage/caregivers",
            data={"username": "cara", "display_name": "Again", "password": "long enough pw"},
        ).status_code
        == 409
    )
    cara = staff_id(deployment, "cara")
    assert (
        ada.post(f"/dashboard/manage/caregivers/{cara}/participants", data={"participant": str(chie["id"])}).status_code
        == 303
    )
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
