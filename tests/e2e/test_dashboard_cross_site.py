"""A link from another site into the dashboard, followed in headless Chromium (issue 17, row 9):
the SameSite=Strict sign-in cookie is not sent on that navigation, and the person must stay signed
in. `localhost` and `127.0.0.1` are different sites to the browser, so the "other site" is a page
served on localhost linking to the dashboard on 127.0.0.1."""

from __future__ import annotations

import http.server
import threading
from collections.abc import Iterator

import pytest
from integration.serverkit import Deployment, deploy, fresh_database

from e2e.dashboard_browser import sign_in, tablet, with_chromium


@pytest.fixture(scope="module")
def dep(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        deployment = deploy(url)
        try:
            yield deployment
        finally:
            deployment.server.stop()


def _other_site(link: str) -> tuple[http.server.ThreadingHTTPServer, str]:
    page = f'<!doctype html><title>Newsletter</title><a id="go" href="{link}">Our dashboard</a>'.encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # http.server's name
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://localhost:{server.server_address[1]}/"


def test_a_link_from_another_site_keeps_the_caregiver_signed_in(dep: Deployment) -> None:
    other, other_url = _other_site(f"{dep.server.http}/dashboard/participants")
    try:

        def body(browser) -> tuple[str, str, list[str]]:
            page = tablet(browser)
            sign_in(page, dep.server.http, "carl")
            page.wait_for_url("**/dashboard/participants")
            page.goto(other_url)
            page.click("#go")
            page.wait_for_url("**/dashboard/participants", wait_until="load")
            page.wait_for_selector("form[action='/dashboard/sign-out']")  # signed in: the sign-out button
            cookies = [c["name"] for c in page.context.cookies(f"{dep.server.http}/dashboard/")]
            return page.url, page.content(), cookies

        url, html, cookies = with_chromium(body)
    finally:
        other.shutdown()
    assert url == f"{dep.server.http}/dashboard/participants"
    assert "taiso_dashboard" in cookies and "sign-in" not in url
