"""A player with their back to the phone (issue 15): the phone, filming a real back view (cam03 of
the shared recording) and sending pictures to the server's detector, asks them to face it. The
server reads the facing after repairing the pose model's front/back flips (server/estimation/
facing.py); the page shows its sentence from the feedback's problem `facing_away`."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from e2e.phone_capture.browser import camera_flags, launch, phone_page, screenshot
from e2e.phone_capture.fake_camera import back_view_y4m

pytestmark = pytest.mark.e2e
FACE_THE_PHONE = {"en-GB": "The phone sees your back. Please turn to face the phone.",
                  "ja-JP": "電話に背中が向いています。電話の方を向いてください。"}  # fmt: skip


@pytest.fixture(scope="module")
def back_view_browser(playwright_driver) -> Iterator[object]:
    browser = launch(playwright_driver, camera_flags(back_view_y4m()))
    try:
        yield browser
    finally:
        browser.close()


@pytest.mark.parametrize("locale", ["en-GB", "ja-JP"])
def test_a_back_to_the_phone_is_asked_to_face_it(live, back_view_browser, new_session, locale):
    session = new_session("Yuki")
    page = phone_page(back_view_browser, locale=locale)
    try:
        page.goto(f"{live.server.http}/capture?mode=frames&code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_selector("body[data-screen=camera]")
        page.wait_for_function(
            "text => document.querySelector('#phase-text').textContent.includes(text)",
            arg=FACE_THE_PHONE[locale],
            timeout=90_000,
        )
        if locale == "en-GB":
            screenshot(page, "face-the-phone")
    finally:
        page.context.close()
