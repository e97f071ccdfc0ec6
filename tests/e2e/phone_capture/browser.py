"""Debian's headless Chromium (installed by scripts/setup), driven by Playwright, with a fake camera
that plays the demo video. Never downloads a browser: Playwright is pointed at /usr/bin/chromium and
makes a new empty profile (--user-data-dir) for each launch."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from e2e.phone_capture.fake_camera import demo_y4m

CHROMIUM = os.environ.get("TAISO_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
PHONE = {"width": 390, "height": 844}
SCREENSHOTS = Path(__file__).resolve().parents[3] / "docs" / "screenshots"
# No network but loopback: nothing may phone home, and nothing is fetched from the internet.
QUIET_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def camera_flags(video: Path) -> list[str]:
    return [
        "--use-fake-device-for-media-stream",
        "--use-fake-ui-for-media-stream",
        f"--use-file-for-fake-video-capture={video}",
    ]


def launch(playwright, extra: list[str] | None = None, env: dict | None = None):
    """`env` e.g. a HOME whose NSS database (~/.pki/nssdb) trusts a certificate authority."""
    if not Path(CHROMIUM).is_file():
        pytest.fail(f"Chromium is not installed at {CHROMIUM}: run scripts/setup")
    return playwright.chromium.launch(
        executable_path=CHROMIUM, headless=True, args=QUIET_FLAGS + (extra or []), env=env
    )


def phone_page(browser, locale: str = "en-GB", scale: float = 1):
    """A new phone-sized page in its own context (fresh storage), English unless told; `scale`:
    device pixels per CSS pixel (3 on the 390x844 phones of issue 18)."""
    context = browser.new_context(
        viewport=PHONE, device_scale_factor=scale, locale=locale, is_mobile=True, has_touch=True
    )
    page = context.new_page()
    page.set_default_timeout(30_000)
    return page


def demo_camera_flags(upright: bool = False) -> list[str]:
    return camera_flags(demo_y4m(upright))


def screenshot(page, name: str) -> None:
    """docs/screenshots/phone-NAME.png at phone size (in CSS pixels, whatever the device scale)."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / f"phone-{name}.png"), scale="css")
