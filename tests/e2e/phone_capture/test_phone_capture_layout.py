"""The phone page on a 390x844 phone (device scale 3) held upright, in English and Japanese (issue
18): in every screen the player goes through, the instruction and the big button (and the T figure
in the T-pose phase) are inside the first 844 pixels without scrolling, also with the longest
sentence that screen can show, and the text keeps its large size. Screenshots:
docs/screenshots/phone-390x844-*.png."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from integration.serverkit import Deployment

from e2e.phone_capture.browser import PHONE, demo_camera_flags, launch, phone_page, screenshot

pytestmark = pytest.mark.e2e
LOCALES = Path(__file__).resolve().parents[3] / "clients" / "phone_capture" / "src" / "locales"
BIG_BUTTON_PX = 64  # the height of the one big button of each screen
TEXT_PX = 20  # instructions' font size (1.375rem = 22 px): not shrunk to make things fit
BUTTON_TEXT_PX = 24
TITLE_PX = 28

MEASURE = """([ids, text, notice]) => {
  if (text !== null) document.getElementById("phase-text").textContent = text;
  if (notice !== null) {
    const el = document.getElementById("notice");
    el.textContent = notice;
    el.hidden = false;
  }
  const box = (id) => {
    const el = document.getElementById(id);
    const r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) return null;  // not shown
    return { top: r.top, bottom: r.bottom, left: r.left, right: r.right, height: r.height,
             font: parseFloat(getComputedStyle(el).fontSize) };
  };
  return { screen: document.body.dataset.screen, phase: document.body.dataset.phase || null,
           scroll: document.scrollingElement.scrollTop,
           boxes: Object.fromEntries(ids.map((id) => [id, box(id)])) };
}"""


def catalogue(lang: str) -> dict:
    return json.loads((LOCALES / f"{lang}.json").read_text(encoding="utf-8"))


def longest_texts(lang: str) -> dict[str, str]:
    """Per phase of the camera screen, the longest sentence its instruction line can show."""
    c = catalogue(lang)
    placement = [c["placement"][k] for k in ("waiting", "no_person", "step_back", "come_closer", "good")]
    count = c["result"]["count"].replace("{n}", "12").replace("{match}", "100")
    return {
        "placement": max(placement, key=len),
        "calibration": max([c["calibration"]["t_pose"], *placement], key=len),
        "ready": max(f"{c['ready']['text']} {count}", f"{c['placement']['no_person']} {count}", key=len),
    }


class HeldPhase:
    """The phone's socket goes through to the real server, but while `hold` is set the server's
    `tracking` feedback reaches the page as `calibrating` and its calibration `done` is kept back: the
    page stays in the phase the test looks at (the server tracks from the first frames)."""

    def __init__(self, page):
        self.hold = True
        page.route_web_socket("**/ws/capture", self._route)

    def _route(self, ws) -> None:
        server = ws.connect_to_server()

        def forward(message: str | bytes) -> None:
            if self.hold and isinstance(message, str):
                msg = json.loads(message)
                if msg.get("type") == "feedback" and msg.get("status") == "tracking":
                    message = json.dumps({**msg, "status": "calibrating"})
                elif msg.get("type") == "calibration" and msg.get("prompt") == "done":
                    return
            ws.send(message)

        server.on_message(forward)


def fits(page, where: str, ids: list[str], text: str | None = None, notice: str | None = None) -> dict:
    """Measures the page as it is (with `text` as the instruction and a banner saying `notice`, if
    given) and checks that every element of `ids` is shown whole in the first screen, unscrolled."""
    seen = page.evaluate(MEASURE, [ids, text, notice])
    assert seen["scroll"] == 0, f"{where}: the page is scrolled"
    for id_, box in seen["boxes"].items():
        assert box is not None, f"{where}: #{id_} is not shown"
        inside = (
            box["top"] >= 0 and box["bottom"] <= PHONE["height"] and box["left"] >= 0 and box["right"] <= PHONE["width"]
        )
        assert inside, f"{where}: #{id_} is not inside the first {PHONE['height']} px: {box}"
    return seen


def big(seen: dict, button: str, text: str | None, title: str | None) -> None:
    """The big button and the text keep the sizes older players read (nothing shrunk to fit)."""
    b = seen["boxes"]
    assert b[button]["height"] >= BIG_BUTTON_PX and b[button]["font"] >= BUTTON_TEXT_PX, b[button]
    if text:
        assert b[text]["font"] >= TEXT_PX, b[text]
    if title:
        assert b[title]["font"] >= TITLE_PX, b[title]


@pytest.fixture(scope="module")
def upright_browser(playwright_driver) -> object:
    browser = launch(playwright_driver, demo_camera_flags(upright=True))
    try:
        yield browser
    finally:
        browser.close()


@pytest.mark.parametrize("locale", ["en-GB", "ja-JP"])
def test_first_screen_holds_the_instruction_and_the_button(live: Deployment, upright_browser, new_session, locale: str):
    lang = locale[:2]
    longest = longest_texts(lang)
    session = new_session(f"Fold {lang}")
    page = phone_page(upright_browser, locale=locale, scale=3)
    held = HeldPhase(page)
    try:
        page.goto(f"{live.server.http}/capture?mode=frames")
        page.wait_for_selector("body[data-screen=join]")
        seen = fits(page, "join", ["join", "code"])
        big(seen, "join", None, None)
        screenshot(page, f"390x844-join-{lang}")

        page.fill("#code", session["players"][0]["join_code"])
        page.click("#join")
        page.wait_for_selector("body[data-screen=permission]")
        big(fits(page, "permission", ["camera-on"]), "camera-on", None, None)
        screenshot(page, f"390x844-permission-{lang}")

        page.click("#camera-on")
        page.wait_for_selector("body[data-screen=camera]")
        page.wait_for_timeout(300)  # the preview's first picture; placement moves on only after 2 s well placed
        ids = ["player", "preview", "phase-title", "phase-text", "next"]
        seen = fits(page, "placement", ids)
        assert seen["phase"] == "placement", seen
        big(seen, "next", "phase-text", "phase-title")
        screenshot(page, f"390x844-placement-{lang}")
        fits(page, "placement, longest instruction", ids, longest["placement"])
        page.wait_for_function("document.body.dataset.status === 'calibrating'", timeout=60_000)
        if page.evaluate("document.body.dataset.phase") == "placement":
            page.click("#next")  # "I am in place"
        page.wait_for_selector("body[data-phase=calibration]")
        ids = ["phase-title", "phase-text", "progress", "tpose", "next"]
        big(fits(page, "calibration", ids), "next", "phase-text", "phase-title")
        screenshot(page, f"390x844-calibration-{lang}")
        fits(page, "calibration, longest instruction", ids, longest["calibration"])

        held.hold = False  # the server's tracking reaches the page: "All set!"
        page.wait_for_selector("body[data-phase=ready]", timeout=60_000)
        ids = ["phase-title", "phase-text", "next"]
        big(fits(page, "ready", ids), "next", "phase-text", "phase-title")
        screenshot(page, f"390x844-ready-{lang}")
        fits(page, "ready, longest instruction", ids, longest["ready"])
        # with the longest banner as well (the slow phone, the lost connection): beside, not over
        notices = catalogue(lang)["notice"]
        seen = fits(
            page,
            "ready, longest instruction and banner",
            [*ids, "notice"],
            longest["ready"],
            max(notices.values(), key=len),
        )
        for id_ in ids:
            a, b = seen["boxes"]["notice"], seen["boxes"][id_]
            assert a["bottom"] <= b["top"] or b["bottom"] <= a["top"], f"the banner covers #{id_}: {seen}"
    finally:
        page.context.close()
