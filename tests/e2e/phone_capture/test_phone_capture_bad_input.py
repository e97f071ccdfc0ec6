"""The phone page's kind answers to bad input, in a real headless Chromium: a wrong code, a server
that cannot be reached, a camera the user refused, no camera at all, Japanese from the browser's
language; and the server's answer when the page was not built."""

from __future__ import annotations

import glob

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from e2e.phone_capture.browser import launch, phone_page, screenshot
from e2e.phone_capture.tcp_relay import TcpRelay
from server.web.capture import make_router

pytestmark = pytest.mark.e2e


def unused_code(live) -> str:
    taken = {p["join_code"] for s in live.ada.get("/api/sessions?limit=100").json() for p in s["players"]}
    return next(c for c in (f"{n:06d}" for n in range(100_000, 1_000_000, 7919)) if c not in taken)


def test_wrong_code_asks_again_with_the_camera_off(live, phone_browser):
    page = phone_page(phone_browser)
    try:
        page.goto(f"{live.server.http}/capture?code={unused_code(live)}")
        page.click("#camera-on")
        page.wait_for_selector("body[data-screen=join] #join-message:not([hidden])")
        assert "not right" in page.inner_text("#join-message")
        assert page.evaluate("document.getElementById('camera').srcObject === null")
        screenshot(page, "wrong-code")
    finally:
        page.context.close()


def test_unreachable_server_offers_to_try_again(live, phone_browser, new_session):
    session = new_session("Sora")
    relay = TcpRelay(live.server.port)
    page = phone_page(phone_browser)
    try:
        page.goto(f"http://127.0.0.1:{relay.port}/capture?code={session['players'][0]['join_code']}")
        relay.close()  # the server is gone once the page is loaded
        page.click("#camera-on")
        page.wait_for_selector("body[data-problem=unreachable]")
        assert "cannot reach the server" in page.inner_text("#problem-title")
        assert page.inner_text("#problem-action") == "Try again"
    finally:
        page.context.close()


def test_camera_refused_explains_how_to_allow_it(playwright_driver, live, new_session):
    session = new_session("Mei")
    browser = launch(playwright_driver, ["--use-fake-device-for-media-stream", "--deny-permission-prompts"])
    try:
        page = phone_page(browser)
        page.goto(f"{live.server.http}/capture?code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_selector("body[data-problem=camera_denied]")
        assert "Allow" in page.inner_text("#problem-text")
        assert page.inner_text("#problem-action") == "Try the camera again"
        screenshot(page, "camera-denied")
    finally:
        browser.close()


@pytest.mark.skipif(bool(glob.glob("/dev/video*")), reason="this machine has a real camera")
def test_no_camera_says_so_and_offers_another_code(playwright_driver, live, new_session):
    session = new_session("Taro")
    browser = launch(playwright_driver, ["--use-fake-ui-for-media-stream"])  # no fake camera: none at all
    try:
        page = phone_page(browser)
        page.goto(f"{live.server.http}/capture?code={session['players'][0]['join_code']}")
        page.click("#camera-on")
        page.wait_for_selector("body[data-problem=camera_no_camera]")
        assert "another phone" in page.inner_text("#problem-text")
        page.click("#problem-action")
        page.wait_for_selector("body[data-screen=join]")
    finally:
        browser.close()


def test_japanese_from_the_browser_and_the_language_button(live, phone_browser):
    page = phone_page(phone_browser, locale="ja-JP")
    try:
        page.goto(f"{live.server.http}/capture")
        assert page.inner_text("[data-screen=join] h1") == "体操に参加する"
        assert page.evaluate("document.documentElement.lang") == "ja"
        screenshot(page, "join-ja")
        page.click("#language")
        assert page.inner_text("[data-screen=join] h1") == "Join the exercise"
        page.reload()  # the choice is remembered
        assert page.inner_text("[data-screen=join] h1") == "Join the exercise"
    finally:
        page.context.close()


def test_unbuilt_page_says_how_to_build_it(tmp_path):
    app = FastAPI()
    app.include_router(make_router(tmp_path))
    client = TestClient(app)
    for path in ("/capture", "/capture/app/main.js"):
        r = client.get(path)
        assert r.status_code == 503 and "scripts/setup" in r.text
        assert str(tmp_path) not in r.text and "/dist" not in r.text  # no server path for anyone to read
    (tmp_path / "index.html").write_text("<!doctype html><title>built</title>")
    assert client.get("/capture").status_code == 200
    assert client.get("/capture/app/..%2F..%2Fetc%2Fpasswd").status_code == 404
    r = client.get("/join?code=482913", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/capture?code=482913"
