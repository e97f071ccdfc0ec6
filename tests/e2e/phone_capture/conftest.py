"""Fixtures of the phone page's browser tests: one live server per module (SQLite, the real
detector), one Chromium with the demo video as its camera, and sessions made by the admin."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from integration.serverkit import Deployment, deploy, fresh_database

from e2e.phone_capture.browser import demo_camera_flags, launch
from server.web.capture import BUILD_DIR

GRACE_S = 30.0


@pytest.fixture(scope="package")  # sync Playwright runs an event loop: stop it after these tests
def playwright_driver() -> Iterator[object]:
    if not (BUILD_DIR / "index.html").is_file():
        pytest.fail(f"the phone page is not built ({BUILD_DIR}): run scripts/setup")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def phone_browser(playwright_driver) -> Iterator[object]:
    browser = launch(playwright_driver, demo_camera_flags())
    try:
        yield browser
    finally:
        browser.close()


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    """A server whose grace period is long enough for a phone to come back."""
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        dep = deploy(url, grace_s=GRACE_S)
        try:
            yield dep
        finally:
            dep.server.stop()


@pytest.fixture
def new_session(live: Deployment):  # a session maker
    """new_session(name) -> a one-player exercise session created by the admin (with its codes)."""

    def make(name: str) -> dict:
        person = live.ada.participant(name)
        return live.ada.session([person["id"]])

    return make
