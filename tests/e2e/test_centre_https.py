"""Trusted https in a centre, as a phone and a tablet see it: headless Chromium whose certificate
store (an NSS database in a temporary HOME, where Chromium on Linux keeps the user's trusted
authorities) has the centre's CA opens the phone page and the dashboard over https without a
warning; the same browser without the CA is stopped by the certificate error."""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from integration.serverkit import Deployment, LiveServer, centre_https

from e2e.dashboard_browser import shot, sign_in, tablet, with_chromium
from e2e.phone_capture.browser import PHONE
from server.tls import fingerprint

pytestmark = pytest.mark.e2e


def trusting_home(home: Path, ca: Path) -> dict:
    """The environment of a browser that trusts `ca` the way an installed authority is trusted."""
    if not shutil.which("certutil"):
        pytest.fail("certutil is missing: apt-get install libnss3-tools (scripts/test does)")
    db = home / ".pki" / "nssdb"
    db.mkdir(parents=True)
    subprocess.run(["certutil", "-N", "-d", f"sql:{db}", "--empty-password"], check=True)
    subprocess.run(["certutil", "-A", "-d", f"sql:{db}", "-n", "Taiso centre", "-t", "C,,", "-i", str(ca)], check=True)
    return {**os.environ, "HOME": str(home)}


@pytest.fixture(scope="module")
def centre(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Deployment, LiveServer, Path]]:
    with centre_https(tmp_path_factory) as running:
        yield running


def test_phone_page_and_dashboard_open_without_a_warning_once_the_ca_is_trusted(centre, tmp_path) -> None:
    dep, server, ca = centre
    session = dep.ada.session([dep.ada.participant("Hana")["id"]])
    code = session["players"][0]["join_code"]

    def untrusted(browser) -> str:
        page = browser.new_page()
        try:
            page.goto(f"{server.http}/capture?code={code}")
        except Exception as exc:  # Playwright's error names the net:: code
            return str(exc)
        return "opened"

    assert "ERR_CERT_AUTHORITY_INVALID" in with_chromium(untrusted)

    def trusted(browser) -> dict:
        phone = browser.new_context(viewport=PHONE, is_mobile=True, has_touch=True).new_page()
        response = phone.goto(f"{server.http}/capture?code={code}")
        seen = {
            "status": response.status,
            "secure": phone.evaluate("window.isSecureContext"),
            "text": phone.inner_text("body"),
        }
        page = tablet(browser)
        sign_in(page, server.http, "ada")
        page.goto(f"{server.http}/dashboard/devices")
        seen["fingerprint"] = page.inner_text("#ca-fingerprint")
        seen["download"] = page.inner_text("#ca-qr-url")
        seen["guides"] = page.locator(".guide").count()
        shot(page, "devices")
        with page.expect_download() as download:
            page.click("#ca-download")
        seen["downloaded"] = Path(download.value.path()).read_bytes()
        return seen

    seen = with_chromium(trusted, env=trusting_home(tmp_path / "home", ca))
    assert seen["status"] == 200 and seen["secure"] is True and seen["text"].strip()
    assert seen["fingerprint"] == fingerprint(ca) and seen["guides"] == 3
    assert seen["download"].startswith("https://") and seen["download"].endswith("/centre-ca.crt")
    from cryptography import x509

    assert x509.load_der_x509_certificate(seen["downloaded"]) == x509.load_pem_x509_certificate(ca.read_bytes())
