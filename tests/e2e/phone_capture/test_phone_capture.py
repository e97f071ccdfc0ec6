"""The phone page in a real headless Chromium whose camera plays the demo video, against a live
server: join, placement, T-pose guidance, camera pictures to the server's detector, keypoints from
the on-phone model, and a dropped connection that resumes within the grace period."""

from __future__ import annotations

import json

import pytest
from integration.serverkit import DisplayRecorder

from e2e.phone_capture.browser import phone_page, screenshot
from e2e.phone_capture.tcp_relay import TcpRelay

pytestmark = pytest.mark.e2e
SEEN = "['calibrating', 'tracking'].includes(document.body.dataset.status)"


def phone_seen(display: DisplayRecorder, camera: str = "main") -> dict:
    """The display's first snapshot in which the server has estimated the phone's player: its
    frames reach the estimator and the display gets the player's skeleton (shoulders seen)."""
    return display.wait_snapshot(
        lambda s: any(
            p["connected"]
            and p["status"] in ("calibrating", "tracking")
            and p["last_frame"]
            and p["last_frame"]["camera"] == camera
            and p.get("keypoints")
            and p["keypoints"][5] is not None
            and p["keypoints"][6] is not None
            for p in s["players"]
        ),
        timeout=60,
    )


class SentMessages:
    """What the page sends on its WebSockets: camera pictures (binary) and text messages."""

    def __init__(self, page):
        self.binary = 0
        self.text: list[dict] = []
        page.on("websocket", lambda ws: ws.on("framesent", self._sent))

    def _sent(self, payload: str | bytes) -> None:
        if isinstance(payload, bytes):
            self.binary += 1
        else:
            self.text.append(json.loads(payload))

    def kinds(self) -> set[str]:
        return {m["type"] for m in self.text}


def test_frames_join_placement_and_tracking(live, phone_browser, new_session):
    session = new_session("Hana")
    display = DisplayRecorder(live.server, session)
    page = phone_page(phone_browser)
    sent = SentMessages(page)
    try:
        page.goto(f"{live.server.http}/capture?mode=frames")
        page.wait_for_selector("body[data-screen=join]")
        page.fill("#code", "12")
        page.click("#join")
        assert "all 6 numbers" in page.inner_text("#join-message")
        page.fill("#code", session["players"][0]["join_code"])
        screenshot(page, "join")
        page.click("#join")
        page.wait_for_selector("body[data-screen=permission]")
        screenshot(page, "permission")
        page.click("#camera-on")
        page.wait_for_selector("body[data-screen=camera]")
        assert page.inner_text("#player") == "Filming: Hana"
        page.wait_for_function(SEEN, timeout=60_000)
        screenshot(page, "placement")
        assert page.inner_text("#mode-name") == "Sending pictures."
        page.wait_for_selector("body[data-awake=yes]", state="attached")  # Wake Lock held: the screen stays on
        # The server tracks without a T-pose (issue 15): its first `tracking` feedback moves the
        # page on to "All set!" (the T-pose is guidance the server asks for, not a gate).
        page.wait_for_selector("body[data-phase=ready]", timeout=60_000)
        assert page.inner_text("#phase-title") == "All set!"
        assert not page.is_visible("#tpose")
        screenshot(page, "ready")
        state = phone_seen(display)
        assert state["players"][0]["participant"] == "Hana"
        assert any(e["kind"] == "player_joined" for e in display.events())
        assert sent.binary > 0 and "keypoints" not in sent.kinds()
        page.click("#next")  # "I have finished": the page leaves
        assert "leave" in {m["type"] for m in sent.text}
    finally:
        page.context.close()
        display.close()


def test_on_device_keypoints_reach_the_display(live, phone_browser, new_session):
    session = new_session("Kenji")
    display = DisplayRecorder(live.server, session)
    page = phone_page(phone_browser)
    sent = SentMessages(page)
    try:
        page.goto(f"{live.server.http}/capture?mode=device&code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_selector("body[data-mode=device][data-screen=camera]")
        assert page.inner_text("#mode-name") == "Finding the body on this phone."
        page.wait_for_function(SEEN, timeout=90_000)
        state = phone_seen(display)
        assert state["players"][0]["participant"] == "Kenji"
        people = [m["people"] for m in sent.text if m["type"] == "keypoints"]
        assert any(len(p) == 1 and len(p[0]["keypoints"]) == 17 for p in people)
        # the model's own 3D landmarks go along (metres, hip midpoint at the origin)
        worlds = [p[0]["world"] for p in people if p and p[0].get("world")]
        assert worlds and all(len(w) == 17 and all(len(j) == 3 for j in w) for w in worlds)
        assert all(abs(sum(w[11][k] + w[12][k] for k in range(3))) < 1e-6 for w in worlds)
        assert sent.binary == 0  # no picture left the phone
        page.wait_for_selector("#seen-by", state="visible", timeout=60_000)  # the phone's skeleton is drawn
        screenshot(page, "on-device")
    finally:
        page.context.close()
        display.close()


def test_dropped_connection_resumes_within_the_grace_period(live, phone_browser, new_session):
    session = new_session("Aiko")
    display = DisplayRecorder(live.server, session)
    relay = TcpRelay(live.server.port)
    page = phone_page(phone_browser)
    try:
        page.goto(f"http://127.0.0.1:{relay.port}/capture?mode=frames&code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_function(SEEN, timeout=60_000)
        before = phone_seen(display)["players"][0]["last_frame"]["frame"]
        assert relay.drop_all() >= 1  # the Wi-Fi drops: every socket dies without a close
        page.wait_for_selector("body[data-link=resumed]", timeout=30_000)
        display.wait_for(lambda e: e["kind"] == "player_reconnected", timeout=30)
        after = display.wait_snapshot(
            lambda s: any(
                p["connected"] and p["last_frame"] and p["last_frame"]["frame"] > before + 3 for p in s["players"]
            ),
            timeout=60,
        )
        # frames are estimated again (one frame may show nobody to the detector on a loaded machine)
        assert after["players"][0]["status"] in ("calibrating", "tracking", "no_person")
        assert [e["kind"] for e in display.events()].count("player_joined") == 1
        assert page.evaluate("document.body.dataset.screen") == "camera"
    finally:
        page.context.close()
        relay.close()
        display.close()


def test_session_end_stops_the_camera(live, phone_browser, new_session):
    session = new_session("Ren")
    page = phone_page(phone_browser)
    sent = SentMessages(page)
    try:
        page.goto(f"{live.server.http}/capture?mode=frames&code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_function(SEEN, timeout=60_000)
        assert page.evaluate("document.getElementById('camera').srcObject !== null")
        page.wait_for_selector("body[data-awake=yes]", state="attached")
        r = live.ada.post(f"/api/sessions/{session['id']}/end")
        assert r.status_code == 200, r.text
        page.wait_for_selector("body[data-problem=session_ended]", timeout=30_000)
        assert page.evaluate("document.getElementById('camera').srcObject === null")
        assert page.evaluate("document.body.dataset.awake") is None  # the screen may sleep again
        assert "has ended" in page.inner_text("#problem-title")
        count = sent.binary
        page.wait_for_timeout(1000)
        assert sent.binary == count  # nothing is sent any more
    finally:
        page.context.close()


def test_second_phone_becomes_the_second_camera(live, phone_browser, new_session):
    session = new_session("Yuki")
    code = session["players"][0]["join_code"]
    first, second = phone_page(phone_browser), phone_page(phone_browser)
    try:
        first.goto(f"{live.server.http}/capture?code={code}")  # the mode is chosen automatically
        first.click("#camera-on")
        first.wait_for_selector("body[data-screen=camera]")
        second.goto(f"{live.server.http}/capture?mode=frames&code={code}")
        second.click("#camera-on")
        second.wait_for_selector("body[data-screen=second]")  # this player already has a camera
        screenshot(second, "second-camera")
        second.click("#as-second")
        second.wait_for_selector("body[data-screen=camera]")
        assert second.inner_text("#player") == "Second camera for Yuki"
        second.wait_for_function(SEEN, timeout=60_000)
        # The first phone tried the on-phone model and says which mode it took, and why.
        first.wait_for_function("document.body.dataset.why !== 'checking'", timeout=60_000)
        mode, why = first.evaluate("[document.body.dataset.mode, document.body.dataset.why]")
        assert (mode, why) in {("device", "phone_fast"), ("frames", "phone_slow"), ("frames", "device_unavailable")}
        assert first.inner_text("#mode-why") in {
            "This phone is quick enough, so no picture leaves the phone.",
            "This phone is too slow to find the body by itself, so the server does it.",
            "This phone cannot find the body by itself, so the server does it.",
        }
    finally:
        first.context.close()
        second.context.close()
