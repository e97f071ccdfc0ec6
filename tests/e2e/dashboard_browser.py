"""A tablet-sized page in Debian's headless Chromium for the dashboard tests (the launch flags and
the Chromium check are the phone tests' own, e2e/phone_capture/browser.py).

Playwright's sync API allows one driver per thread, and the phone tests keep theirs for the whole
pytest session; so each dashboard test drives its own Chromium on a thread of its own."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TypeVar

from integration.serverkit import PASSWORD

from e2e.phone_capture.browser import SCREENSHOTS, launch

TABLET = {"width": 1180, "height": 820}
T = TypeVar("T")


def with_chromium(body: Callable[[object], T], env: dict | None = None) -> T:
    """body(browser) on its own thread with its own Playwright driver; its exception is re-raised."""
    from playwright.sync_api import sync_playwright

    out: dict[str, object] = {}

    def run() -> None:
        try:
            with sync_playwright() as driver:
                browser = launch(driver, env=env)
                try:
                    out["value"] = body(browser)
                finally:
                    browser.close()
        except BaseException as exc:  # handed to the test's thread
            out["error"] = exc

    thread = threading.Thread(target=run, name="dashboard-chromium")
    thread.start()
    thread.join()
    if "error" in out:
        raise out["error"]  # type: ignore[misc]
    return out["value"]  # type: ignore[return-value]


def tablet(browser, locale: str = "en-GB"):  # Playwright types
    context = browser.new_context(viewport=TABLET, locale=locale, has_touch=True, accept_downloads=True)
    page = context.new_page()
    page.set_default_timeout(30_000)
    return page


def shot(page, name: str) -> None:
    """docs/screenshots/dashboard-NAME.png, the whole page."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / f"dashboard-{name}.png"), full_page=True)


def sign_in(page, base: str, username: str, password: str = PASSWORD) -> None:
    page.goto(f"{base}/dashboard/")
    page.fill("#username", username)
    page.fill("#password", password)
    page.click("button[type=submit]")
