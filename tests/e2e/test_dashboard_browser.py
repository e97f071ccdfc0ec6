"""The dashboard in a real headless Chromium (Debian's, via Playwright) on a tablet-sized screen:
a caregiver on a server seeded with six weeks of replayed sessions reads the trends off the movement match
and range-of-motion charts, the calendar and the CSV, and adds a note; staff create a rhythm
session with its tempo and an exercise session, and watch a replayed phone connect. Every page
is photographed into docs/screenshots/dashboard-*.png."""

from __future__ import annotations

import asyncio
import csv
import threading
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from integration.dashboardkit import staff_id
from integration.serverkit import Deployment, deploy, fresh_database

from e2e.dashboard_browser import shot, sign_in, tablet, with_chromium
from e2e.dashboard_seed import TEMPLATE, Seeded, seed_weeks, synth
from server.estimation.range_of_motion import range_of_motion
from server.estimation.synthetic import scaled_motion
from server.estimation.templates import load_template
from server.realtime.phone_client import replay

pytestmark = pytest.mark.e2e
NAME = "Hana <i>Tanaka</i>"
NOTE = "Knee <b>sore</b> today & tired;\nkeep the arms low."


@pytest.fixture(scope="module")
def seeded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Deployment, Seeded, dict]]:
    tmp = tmp_path_factory.mktemp("dashboard")
    with fresh_database("sqlite", str(tmp)) as url:
        dep = deploy(url)
        try:
            carl = staff_id(dep, "carl")
            hana, newcomer = dep.ada.participant(NAME), dep.ada.participant("Kenji Sato")
            for person in (hana, newcomer):
                assert dep.ada.put(f"/api/staff/{carl}/participants/{person['id']}").status_code == 204
            yield dep, seed_weeks(dep, hana, tmp), newcomer
        finally:
            dep.server.stop()


def _slope(values: list[float]) -> float:
    n = len(values)
    mx, my = (n - 1) / 2, sum(values) / n
    return sum((i - mx) * (v - my) for i, v in enumerate(values)) / sum((i - mx) ** 2 for i in range(n))


def _expected_theta3_spans(results: list[dict], arm: str) -> list[float]:
    """Each session's θ3 span (max − min) of its best repetition, oldest session first."""
    best: dict[int, dict] = {}
    for r in results:
        old = best.get(r["session_id"])
        if r["range_of_motion"] and (old is None or r["movement_match"] > old["movement_match"]):
            best[r["session_id"]] = r
    spans = []
    for session_id in sorted(best, key=lambda s: max(x["ended_at"] for x in results if x["session_id"] == s)):
        lo, hi = best[session_id]["range_of_motion"][arm]["theta3"]
        spans.append(hi - lo)
    return spans


def _true_theta3_span(arm: str, scale: float) -> float:
    lo, hi = range_of_motion(scaled_motion(load_template(TEMPLATE).angles, scale))[arm]["theta3"]
    return hi - lo


def test_caregiver_reads_the_seeded_trend_and_exports_the_csv(seeded, tmp_path: Path) -> None:
    with_chromium(lambda browser: _caregiver(browser, *seeded, tmp_path))


def _caregiver(chromium, dep: Deployment, seed: Seeded, newcomer: dict, tmp_path: Path) -> None:
    base = dep.server.http
    page = tablet(chromium)
    page.goto(f"{base}/dashboard/participants")
    assert page.url.endswith("/dashboard/sign-in")
    shot(page, "sign-in")
    sign_in(page, base, "carl", "not the password")
    assert "not right" in page.inner_text("#sign-in-message")
    sign_in(page, base, "carl")
    page.wait_for_url("**/dashboard/participants")

    row = page.locator(f'li.person[data-participant="{seed.participant["id"]}"]')
    assert row.locator("a.name").inner_text() == NAME  # the markup is text, not tags
    assert row.locator(".trend").get_attribute("data-trend") == "improving"
    weeks = [int(d) for d in row.locator(".weeks li").evaluate_all("els => els.map(e => e.dataset.days)")]
    assert weeks[-seed.weeks - 1 :] == [2] * seed.weeks + [0]  # two sessions a week, every seeded week; none this week
    shot(page, "participants")

    row.locator("a.name").click()
    page.wait_for_selector("#dtw-chart")
    assert page.inner_text("#participant-name") == NAME
    points = page.locator("#dtw-chart .point").evaluate_all(
        "els => els.map(e => [e.dataset.time, Number(e.dataset.value)])"
    )
    results = dep.carl.get(f"/api/participants/{seed.participant['id']}/results").json()
    best: dict[int, float] = {}
    for r in results:  # each session's best movement match (0-100, higher is better)
        best[r["session_id"]] = max(best.get(r["session_id"], 0.0), r["movement_match"])
    assert [round(v, 3) for _, v in points] == [round(best[s["id"]], 3) for s in seed.sessions]
    values = [v for _, v in points]
    assert all(0 <= v <= 100 for v in values)
    assert _slope(values) > 0 and sum(values[:2]) < sum(values[-2:])  # wider, cleaner week by week
    times = [datetime.fromisoformat(t) for t, _ in points]
    assert (times[-1] - times[0]).days >= 7 * (seed.weeks - 1)
    assert page.locator("svg.calendar .day.attended").count() == len(seed.sessions)
    assert page.locator("#sessions-table tbody tr").count() == 10
    assert page.locator("#sessions-table tbody tr td:nth-child(2)").all_inner_texts() == ["Follow the exercise"] * 10
    assert page.locator(".trend").first.get_attribute("data-trend") == "improving"

    # range of motion: θ3 (raising the arms sideways) widens week by week, as the streams were made
    for arm in ("left", "right"):
        spans = page.locator(f'#rom-{arm} .series[data-series="θ3 raise sideways"] .point').evaluate_all(
            "els => els.map(e => Number(e.dataset.value))"
        )
        assert [round(v, 2) for v in spans] == [round(v, 2) for v in _expected_theta3_spans(results, arm)]
        assert len(spans) == len(seed.sessions) and _slope(spans) > 0
        assert sum(spans[-2:]) / 2 > sum(spans[:2]) / 2 + 20, spans  # degrees wider in the last week
        # and close to the truth the streams were rendered from (the template's θ3 range, scaled)
        truth = [_true_theta3_span(arm, s) for s in seed.motion_scale for _ in range(len(spans) // seed.weeks)]
        assert all(abs(v - t) < 30 for v, t in zip(spans, truth, strict=True)), (spans, truth)
        assert all(abs(v - t) < 10 for v, t in zip(spans[-2:], truth[-2:], strict=True)), (spans, truth)
        assert page.locator(f"#rom-{arm} + ul.legend li").count() == 3  # θ2, θ3, θ4, each its own marker
    assert page.locator("#rom-table tbody tr").count() == 10
    page.click("#rom-table-box summary")
    assert page.is_visible("#rom-table")
    page.click("#rom-table-box summary")

    # a note, written with markup: stored as text, shown as text
    page.fill("#note-text", NOTE)
    page.click("#add-note")
    page.wait_for_selector("#notes-list li")
    assert page.inner_text("#notes-list li .text") == NOTE
    assert page.locator("#notes-list li .text b").count() == 0
    assert dep.carl.get("/api/me").json()["display_name"] in page.inner_text("#notes-list li .meta")
    assert [n["text"] for n in dep.carl.get(f"/api/participants/{seed.participant['id']}/notes").json()] == [NOTE]
    page.goto(page.url.split("#")[0])
    shot(page, "participant")

    with page.expect_download() as download:
        page.click("#csv-link")
    path = tmp_path / "results.csv"
    download.value.save_as(path)
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(results) and {r["template"] for r in rows} == {TEMPLATE}
    assert [(int(r["session_id"]), float(r["dtw_score"])) for r in rows] == [
        (r["session_id"], r["dtw_score"]) for r in results
    ]
    for row, result in zip(rows, results, strict=True):
        for arm in ("left", "right"):
            lo, hi = result["range_of_motion"][arm]["theta3"]
            assert (float(row[f"{arm}_theta3_min"]), float(row[f"{arm}_theta3_max"])) == (lo, hi)

    page.click("a.lang[lang=ja]")
    page.wait_for_selector("html[lang=ja]")
    assert "セッションごとの一番良い動きの一致度" in page.content()
    assert page.locator(".trend").first.inner_text().endswith("良くなっています")
    shot(page, "participant-ja")
    page.click("a.lang[lang=en]")

    page.goto(f"{base}/dashboard/participants/{newcomer['id']}")
    assert page.is_visible("#no-results")
    shot(page, "participant-no-results")
    page.context.close()


def test_staff_create_a_session_and_see_a_replayed_phone_connect(seeded, tmp_path: Path) -> None:
    dep, _, newcomer = seeded
    with_chromium(lambda browser: _staff(browser, dep, newcomer, tmp_path))


def _staff(chromium, dep: Deployment, newcomer: dict, tmp_path: Path) -> None:
    base = dep.server.http
    page = tablet(chromium)
    sign_in(page, base, "ada")
    page.wait_for_url("**/dashboard/participants")
    page.click("nav a[href='/dashboard/manage/participants']")
    page.wait_for_selector("#participants-table")
    shot(page, "manage-participants")
    page.click("nav a[href='/dashboard/manage/caregivers']")
    page.wait_for_selector("section.caregiver")
    shot(page, "manage-caregivers")
    page.click("nav a[href='/dashboard/sessions']")
    page.wait_for_selector("#sessions-list")
    shot(page, "sessions")

    # a rhythm session at a slower tempo: the game's settings, with their ranges, only for that game
    page.click("#new-session")
    page.wait_for_url("**/dashboard/sessions/new")
    page.wait_for_load_state("load")  # the style sheet hides the other games' settings
    assert not page.is_visible("#rhythm-tempo_bpm")
    page.select_option("#game", "rhythm")
    assert page.is_visible("#rhythm-tempo_bpm") and not page.is_visible("#whack_a_mole-moles")
    assert not page.is_visible("#boccia-ends") and not page.is_visible("#template")  # no exercise for a game
    assert page.inner_text("#rhythm-tempo_bpm-range") == "From 30 to 120 (standard: 60)"
    page.fill("#rhythm-tempo_bpm", "50")
    page.fill("#rhythm-rounds", "2")
    page.check(f'input[name=participant][value="{newcomer["id"]}"]')
    shot(page, "session-new-rhythm")
    page.click("#start-session")
    page.wait_for_selector("#session-options")
    assert page.inner_text("#session-options") == "Tempo (beats per minute) 50, Rounds 2"
    rhythm_id = int(urlsplit(page.url).path.rsplit("/", 1)[1])  # the display token may still be in the fragment
    assert dep.ada.get(f"/api/sessions/{rhythm_id}").json()["options"] == {"tempo_bpm": 50.0, "rounds": 2}
    page.click("#end-session")
    page.wait_for_selector("#session-summary >> text=This session has ended")  # its summary, no codes
    assert page.locator(".join-code").count() == 0 and page.locator("#live-status").count() == 0

    page.click("nav a[href='/dashboard/sessions']")
    page.click("#new-session")
    assert page.input_value("#game") == "exercise"  # the plain exercise is the default
    page.select_option("#template", TEMPLATE)
    page.check(f'input[name=participant][value="{newcomer["id"]}"]')
    shot(page, "session-new")
    page.click("#start-session")
    page.wait_for_selector("#live-status >> text=Live status is on.")
    assert "#" not in page.url  # the display token left the address bar (kept for this tab)
    code = page.locator(".join-code").get_attribute("data-code")
    assert code and page.locator(".qr svg").count() == 1
    box = page.locator("dl.live[data-slot='0']")
    assert box.locator(".phone").inner_text() == "Not connected" or box.get_attribute("data-connected") is None

    stream = synth(tmp_path / "phone.jsonl", noise_px=1.0, seed=7)
    done: dict[str, object] = {}
    phone = threading.Thread(
        target=lambda: done.update(report=asyncio.run(replay(stream, f"{dep.server.ws}/ws/capture", code, speed=1.0))),
        daemon=True,
    )
    phone.start()
    page.wait_for_selector("dl.live[data-slot='0'][data-connected='true']")
    assert box.locator(".phone").inner_text() == "Connected"
    page.wait_for_selector("dl.live[data-slot='0'] .mode >> text=Its own keypoints")  # replay sends keypoints
    page.wait_for_selector("dl.live[data-slot='0'][data-status='tracking']")
    page.wait_for_function("() => parseInt(document.querySelector(\"dl.live[data-slot='0'] .rate\").textContent) > 0")
    shot(page, "session-live")
    phone.join(timeout=60)
    assert done["report"].acked > 0
    page.wait_for_selector("dl.live[data-slot='0'][data-connected='false']")
    assert box.locator(".mode").inner_text() == "–" and box.locator(".rate").inner_text() == "–"
    page.click("#end-session")
    page.wait_for_selector("#session-summary")
    assert page.locator("#session-summary .count").inner_text() != "0"  # the phone's results
    page.click(".tools button[type=submit]")  # sign out: the cookie goes, the token is revoked
    page.wait_for_url("**/dashboard/sign-in")
    page.goto(f"{base}/dashboard/sessions")
    assert page.url.endswith("/dashboard/sign-in")
    page.context.close()
