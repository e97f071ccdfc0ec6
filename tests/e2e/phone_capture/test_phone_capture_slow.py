"""The "this phone is a little slow" banner (issue 18): not during the warm-up (the first answers
are always slow), only after sustained slowness, and then in the flow of the page: it covers
neither the instruction nor the big button, which stay in the first 844 px. The slowness is real:
a relay between the 390x844 phone (device scale 3) and the live server holds the server's answers
back (a slow network or server: the page sends the next picture only after the last answer)."""

from __future__ import annotations

import time

import pytest
from integration.serverkit import Deployment

from e2e.phone_capture.browser import PHONE, phone_page, screenshot
from e2e.phone_capture.tcp_relay import TcpRelay

pytestmark = pytest.mark.e2e
SLOW_START_S = 11.0  # answers held back this long from the camera screen on (0.8 s each)
SLOW_TEXT = "a little slow"
BOXES = """(ids) => Object.fromEntries(ids.map((id) => {
  const r = document.getElementById(id).getBoundingClientRect();
  return [id, { top: r.top, bottom: r.bottom, left: r.left, right: r.right }];
}))"""


def slow_banner(page) -> bool:
    return page.is_visible("#notice") and SLOW_TEXT in page.inner_text("#notice")


def pictures_sent(page) -> list[float]:
    """Times (time.monotonic) of the binary pictures the page sends."""
    sent: list[float] = []

    def framesent(payload: str | bytes) -> None:
        if isinstance(payload, bytes):
            sent.append(time.monotonic())

    page.on("websocket", lambda ws: ws.on("framesent", framesent))
    return sent


def overlap(a: dict, b: dict) -> bool:
    return a["top"] < b["bottom"] and b["top"] < a["bottom"] and a["left"] < b["right"] and b["left"] < a["right"]


def test_slow_banner_only_after_sustained_slowness_and_in_the_flow(live: Deployment, phone_browser, new_session):
    session = new_session("Slow")
    relay = TcpRelay(live.server.port)
    page = phone_page(phone_browser, scale=3)
    sent = pictures_sent(page)
    try:
        page.goto(f"http://127.0.0.1:{relay.port}/capture?mode=frames&code={session['players'][0]['join_code']}")
        relay.delay_s = 0.8  # a slow start: every answer 0.8 s late (fewer than 2 a second)
        page.click("#camera-on")
        page.wait_for_selector("body[data-screen=camera]")
        start = time.monotonic()
        shown_at = []
        while (now := time.monotonic()) - start < SLOW_START_S + 8:
            if relay.delay_s and now - start > SLOW_START_S:
                relay.delay_s = 0.0  # warmed up: answers come at once
            if slow_banner(page):
                shown_at.append(round(now - start, 1))
            page.wait_for_timeout(250)
        slow_part = [t for t in sent if t - start < SLOW_START_S]
        fast_part = [t for t in sent if t - start > SLOW_START_S + 4]
        assert len(slow_part) < 2 * SLOW_START_S, "the start was not slow"
        assert len(fast_part) >= 2 * 4, f"the server is too slow here to test: {len(fast_part)} pictures in 4 s"
        assert shown_at == [], f"the slow banner came during the warm-up (at {shown_at} s)"

        relay.delay_s = 1.0  # a phone slow for good
        page.wait_for_function(f"document.getElementById('notice').innerText.includes('{SLOW_TEXT}')", timeout=60_000)
        boxes = page.evaluate(BOXES, ["notice", "phase-title", "phase-text", "next"])
        for id_ in ("phase-title", "phase-text", "next"):
            assert not overlap(boxes["notice"], boxes[id_]), f"the banner covers #{id_}: {boxes}"
        for id_, box in boxes.items():
            assert box["top"] >= 0 and box["bottom"] <= PHONE["height"], f"#{id_} below the fold: {boxes}"
        assert page.evaluate("document.scrollingElement.scrollTop") == 0
        screenshot(page, "390x844-slow")
    finally:
        page.context.close()
        relay.close()
