"""Depth watchers and visitor counts (issue 20): an admin issues a watcher token, `taiso depth
watch`'s reports (test_depth_watch_command.py runs the command) are stored as the day's counts per
centre over a real socket, an idle kiosk display is told to invite while someone lingers, garbage
gets a clear refusal, the dashboard shows the counts."""

from __future__ import annotations

import threading
from contextlib import closing

import httpx

from integration.dashboardkit import dashboard
from integration.serverkit import Deployment
from server.api.visitors import centre_today
from server.realtime.visitors import STALE_S, VisitorPresence

KEY = "d" * 40


def new_watcher(dep: Deployment, name: str = "Hall camera") -> str:
    r = dep.ada.post("/api/depth-watchers", json={"name": name})
    assert r.status_code == 201, r.text
    assert r.json()["name"] == name and len(r.json()["token"]) >= 32
    return r.json()["token"]


def report(dep: Deployment, token: str, body: object) -> httpx.Response:
    return httpx.post(
        f"{dep.server.http}/api/depth-watchers/report",
        json=body,
        headers={"Authorization": f"Bearer {token}"},
        timeout=10,
    )


def attract(dep: Deployment) -> bool:
    return httpx.post(f"{dep.server.http}/api/displays/pair", json={"key": KEY}, timeout=10).json()["attract"]


def today_row(api) -> dict | None:
    rows = api.get("/api/visitors").json()
    return rows[0] if rows and rows[0]["day"] == centre_today("").isoformat() else None


def test_presence_goes_stale_and_follows_centres() -> None:
    now = [0.0]
    seen = VisitorPresence(clock=lambda: now[0])
    seen.report(1, centre_id=7, interested=1)
    assert seen.attract(7) and seen.attract(None) and not seen.attract(8)
    now[0] += STALE_S + 0.1  # the watcher went silent: nobody is being invited
    assert not seen.attract(7)
    seen.report(1, 7, 0)
    assert not seen.attract(7)
    seen.report(2, 8, 2)
    seen.forget(2)
    assert not seen.attract(None)


def test_reports_count_visitors_per_centre_and_day_and_drive_attract(deployment: Deployment) -> None:
    dep = deployment
    token = new_watcher(dep)
    before = today_row(dep.ada) or {"visitors": 0, "interested": 0}
    assert not attract(dep)
    r = report(dep, token, {"in_view": 1, "interested": 0, "events": [{"event": "arrived", "person": 0}]})
    assert r.status_code == 200 and r.json()["visitors"] == 1
    assert not attract(dep)
    r = report(
        dep,
        token,
        {
            "in_view": 2,
            "interested": 1,
            "events": [{"event": "arrived", "person": 1}, {"event": "interested", "person": 0}],
        },
    )
    assert r.json() == {"day": centre_today("").isoformat(), "visitors": 1, "interested": 1}
    assert attract(dep)  # an unattached kiosk display follows the server's watchers
    row = today_row(dep.ada)
    assert row["visitors"] - before["visitors"] == 2 and row["interested"] - before["interested"] == 1
    assert today_row(dep.carl) == row  # caregivers read the counts too
    assert today_row(dep.bob) is None  # another centre's are not theirs
    report(
        dep,
        token,
        {"in_view": 0, "interested": 0, "events": [{"event": "left", "person": 0}, {"event": "left", "person": 1}]},
    )
    assert not attract(dep)
    assert today_row(dep.ada) == row  # leaving counts nothing
    listed = dep.ada.get("/api/depth-watchers").json()
    assert [w["name"] for w in listed] == ["Hall camera"] and listed[0]["last_report_at"].endswith("Z")
    assert "token" not in listed[0] and "token_hash" not in listed[0]
    assert dep.carl.get("/api/depth-watchers").status_code == 403
    assert dep.bob.get("/api/depth-watchers").json() == []


def test_watchers_reporting_at_once_lose_no_count(deployment: Deployment) -> None:
    dep = deployment
    tokens = [new_watcher(dep, f"camera {n}") for n in range(4)]
    before = (today_row(dep.ada) or {"visitors": 0})["visitors"]
    arrive = {"in_view": 1, "interested": 0, "events": [{"event": "arrived", "person": 0}]}
    answers: list[int] = []
    threads = [
        threading.Thread(target=lambda t=t: answers.extend(report(dep, t, arrive).status_code for _ in range(5)))
        for t in tokens
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert answers == [200] * 20
    assert today_row(dep.ada)["visitors"] - before == 20


def test_garbage_from_a_watcher_is_refused_clearly(deployment: Deployment) -> None:
    dep = deployment
    token = new_watcher(dep, "noisy")
    url = f"{dep.server.http}/api/depth-watchers/report"
    auth = {"Authorization": f"Bearer {token}"}
    before = today_row(dep.ada)
    for body in (
        {"in_view": -1, "interested": 0},
        {"in_view": 1, "interested": 2},
        {"in_view": 10**30, "interested": 0},
        {"in_view": 1, "interested": 0, "pictures": "x"},
        {"in_view": 1, "interested": 0, "events": [{"event": "danced", "person": 1}]},
        {"in_view": 1, "interested": 0, "events": [{"event": "arrived"}] * 501},
        [1, 2],
        "no",
    ):
        r = httpx.post(url, json=body, headers=auth, timeout=10)
        assert r.status_code == 422 and r.json()["detail"]["code"] == "invalid_request", body
    r = httpx.post(url, content=b"\xff{not json", headers={**auth, "Content-Type": "application/json"}, timeout=10)
    assert r.status_code == 400 and r.json()["detail"]["code"] == "bad_request"  # not JSON at all
    for bad in ("", "Bearer nope", f"Bearer {token}x"):
        r = httpx.post(url, json={"in_view": 0, "interested": 0}, headers={"Authorization": bad}, timeout=10)
        assert r.status_code == 401 and r.json()["detail"]["code"] == "token_invalid"
    assert today_row(dep.ada) == before
    assert report(dep, token, {"in_view": 0, "interested": 0}).status_code == 200  # still fine after all that
    # a removed watcher's token stops working
    watcher = next(w for w in dep.ada.get("/api/depth-watchers").json() if w["name"] == "noisy")
    assert dep.ada.client.delete(f"/api/depth-watchers/{watcher['id']}").status_code == 204
    assert report(dep, token, {"in_view": 0, "interested": 0}).status_code == 401
    assert dep.bob.client.delete(f"/api/depth-watchers/{watcher['id']}").status_code == 404


def test_dashboard_visitors_page(deployment: Deployment) -> None:
    dep = deployment
    token = new_watcher(dep, "page camera")
    report(
        dep,
        token,
        {
            "in_view": 1,
            "interested": 1,
            "events": [{"event": "arrived", "person": 0}, {"event": "interested", "person": 0}],
        },
    )
    row = today_row(dep.ada)
    words_of = {"en": ("Visitors per day", "Stayed a while"), "ja": ("日ごとの来場者", "しばらく留まった人")}
    for lang, words in words_of.items():
        with closing(dashboard(dep.server.http, "ada", lang=lang)) as browser:
            page = browser.get("/dashboard/visitors")
            assert page.status_code == 200
            html = page.text
            assert all(w in html for w in words)
            assert f'<td>{row["day"]}</td><td class="number">{row["visitors"]}</td>' in html
            assert "page camera" in html
    with closing(dashboard(dep.server.http, "ada")) as browser:
        added = browser.post("/dashboard/visitors/watchers", data={"name": "Lobby camera"})
        assert added.status_code == 201 and "taiso depth watch --server" in added.text
        shown = added.text.split('id="watcher-command">')[1].split("</code>")[0]
        new_token = shown.split("--token ")[1].strip()
        assert report(dep, new_token, {"in_view": 0, "interested": 0}).status_code == 200
        assert browser.post("/dashboard/visitors/watchers", data={"name": " "}).status_code == 422
    with closing(dashboard(dep.server.http, "carl")) as browser:  # caregivers see the counts, not the cameras
        html = browser.get("/dashboard/visitors").text
        assert "Visitors per day" in html and "depth-cameras" not in html
