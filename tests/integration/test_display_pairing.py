"""Displays that pair themselves (server/realtime/pairing.py, server/api/displays.py): a display with
only its own key gets a pairing code, staff attach it to a session (and move it to the next one),
it subscribes with its key; display tokens can be re-issued at any time; the dashboard's forms."""

from __future__ import annotations

import re

import pytest

from integration.dashboardkit import dashboard
from integration.serverkit import Deployment, recv, send, ws_connect
from server.realtime.pairing import FORGET_AFTER_S, LIMIT, DisplayPairings

KEY = "k" * 40


def subscribe(dep: Deployment, session_id: int, token: str) -> tuple[str, int | None]:
    """('subscribed', None) or ('closed', close code)."""
    from websockets.exceptions import ConnectionClosed

    ws = ws_connect(dep.server, "/ws/display")
    try:
        send(ws, {"type": "subscribe", "v": 1, "session": session_id, "token": token})
        try:
            first = recv(ws)
            if first["type"] == "subscribed":
                return "subscribed", None
            recv(ws)
        except ConnectionClosed as exc:
            return "closed", exc.rcvd.code if exc.rcvd else None
        return first["type"], None
    finally:
        ws.close()


def test_pairings_in_memory() -> None:
    now = [0.0]
    pairings = DisplayPairings(clock=lambda: now[0])
    entry = pairings.poll(KEY)
    assert re.fullmatch(r"\d{6}", entry.code) and entry.session_id is None
    assert pairings.poll(KEY).code == entry.code  # the same display keeps its code
    assert pairings.attach("000000" if entry.code != "000000" else "111111", 1, 5) is None
    assert pairings.attach(entry.code, 1, 5) is entry and pairings.may_watch(KEY, 5)
    assert not pairings.may_watch(KEY, 6) and not pairings.may_watch("x" * 40, 5)
    assert pairings.attach(entry.code, 2, 9) is None  # another centre cannot take it over
    assert pairings.attach(entry.code, 1, 6).session_id == 6 and not pairings.may_watch(KEY, 5)  # moved
    assert [e.code for e in pairings.of_centre(1)] == [entry.code] and pairings.of_centre(2) == []
    now[0] += FORGET_AFTER_S + 1  # switched off: forgotten; on again it shows a new code
    assert pairings.of_centre(1) == [] and not pairings.may_watch(KEY, 6)
    assert pairings.poll(KEY).session_id is None
    for n in range(LIMIT + 50):  # anyone may ask for codes: the waiting ones are bounded
        now[0] += 0.001
        pairings.poll(f"{n:040d}")
    assert len(pairings._by_key) == LIMIT


def test_a_display_pairs_is_attached_moved_and_subscribes_with_its_key(deployment: Deployment) -> None:
    ada, dep = deployment.ada, deployment
    first = ada.session([ada.participant("Hana")["id"]])
    second = ada.session([ada.participant("Kenji")["id"]])
    r = ada.client.post("/api/displays/pair", json={"key": KEY}, headers={"Authorization": ""})
    assert r.status_code == 200 and r.json()["session"] is None
    code = r.json()["code"]
    assert subscribe(dep, first["id"], KEY) == ("closed", 4003)  # not attached yet

    assert ada.post(f"/api/sessions/{first['id']}/displays", json={"code": code}).json()["session"] == first["id"]
    assert ada.client.post("/api/displays/pair", json={"key": KEY}).json() == {
        "code": code,
        "session": first["id"],
        "attract": False,
    }
    assert subscribe(dep, first["id"], KEY) == ("subscribed", None)
    assert ada.get("/api/displays").json() == [{"code": code, "session": first["id"]}]

    ada.post(f"/api/sessions/{second['id']}/displays", json={"code": code})  # the next class
    assert ada.client.post("/api/displays/pair", json={"key": KEY}).json()["session"] == second["id"]
    assert subscribe(dep, second["id"], KEY) == ("subscribed", None)
    assert subscribe(dep, first["id"], KEY) == ("closed", 4003)

    # other centres and unknown codes
    bob_session = deployment.bob.session([deployment.bob.participant("Bo")["id"]])
    r = deployment.bob.post(f"/api/sessions/{bob_session['id']}/displays", json={"code": code})
    assert r.status_code == 404 and r.json()["detail"]["code"] == "pairing_code_unknown"
    assert deployment.bob.post(f"/api/sessions/{second['id']}/displays", json={"code": code}).status_code == 404
    assert deployment.bob.get("/api/displays").json() == []
    wrong = "123456" if code != "123456" else "654321"
    r = ada.post(f"/api/sessions/{first['id']}/displays", json={"code": wrong})
    assert r.status_code == 404 and r.json()["detail"]["code"] == "pairing_code_unknown"
    assert ada.client.post("/api/displays/pair", json={"key": "short"}).status_code == 422
    assert ada.post(f"/api/sessions/{first['id']}/end").status_code in (200, 204)
    r = ada.post(f"/api/sessions/{first['id']}/displays", json={"code": code})
    assert r.status_code == 409 and r.json()["detail"]["code"] == "session_ended"
    assert subscribe(dep, second["id"], KEY) == ("subscribed", None)  # still on its session


def test_staff_reissue_a_display_token_at_any_time(deployment: Deployment) -> None:
    ada = deployment.ada
    session = ada.session([ada.participant("Mari")["id"]])
    old = session["display_token"]
    r = ada.post(f"/api/sessions/{session['id']}/display-token")
    assert r.status_code == 200
    new = r.json()["display_token"]
    assert new != old
    assert subscribe(deployment, session["id"], new) == ("subscribed", None)
    assert subscribe(deployment, session["id"], old) == ("closed", 4003)
    assert deployment.bob.post(f"/api/sessions/{session['id']}/display-token").status_code == 404


@pytest.mark.parametrize("lang", ["en", "ja"])
def test_dashboard_attaches_moves_and_reissues(deployment: Deployment, lang: str) -> None:
    ada = deployment.ada
    key = f"{lang}-display-key-0123456789"
    code = ada.client.post("/api/displays/pair", json={"key": key}).json()["code"]
    sessions = [ada.session([ada.participant(f"P{lang}{n}")["id"]]) for n in range(2)]
    page = dashboard(deployment.server.http, "ada")
    page.cookies.set("taiso_lang", lang)
    path = f"/dashboard/sessions/{sessions[0]['id']}"
    r = page.post(f"{path}/displays", data={"code": f"{code[:3]} {code[3:]}"})  # typed with a space
    assert r.status_code == 303 and r.headers["location"].endswith("#big-screen")
    html = page.get(path).text
    assert f"{code[:3]} {code[3:]}" in html and 'class="display-here"' in html
    other = page.get(f"/dashboard/sessions/{sessions[1]['id']}").text  # offered to move it here
    assert 'class="move"' in other and f'value="{code}"' in other
    page.post(f"/dashboard/sessions/{sessions[1]['id']}/displays", data={"code": code})
    assert ada.client.post("/api/displays/pair", json={"key": key}).json()["session"] == sessions[1]["id"]
    r = page.post(f"{path}/displays", data={"code": "000 00"})
    html = page.get(r.headers["location"].partition("#")[0]).text
    assert {"en": "No big screen shows this code", "ja": "この番号の大画面が見つかりません"}[lang] in html
    r = page.post(f"{path}/display-token")
    assert r.status_code == 303 and re.search(r"#display=[\w%-]+$", r.headers["location"])
    token = r.headers["location"].rpartition("#display=")[2]
    assert subscribe(deployment, sessions[0]["id"], token) == ("subscribed", None)
