"""The Godot display over wss:// to a server whose certificate the centre's CA signed (server/tls.py):
with the CA (`--ca=FILE`, as `taiso display` passes it) it subscribes and follows the session to
its end; without it the TLS handshake fails and it never goes live (issue 18's `-0x2700`)."""

from __future__ import annotations

import ssl
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from integration.serverkit import PASSWORD, Deployment, LiveServer, centre_https

from e2e.godotkit import Display, require_godot
from server.tls import CA_CERT

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def https_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Deployment, LiveServer, Path]]:
    require_godot()
    with centre_https(tmp_path_factory) as running:
        yield running


def test_the_display_connects_over_wss_when_it_trusts_the_centre_ca(https_server, tmp_path: Path) -> None:
    dep, server, ca = https_server
    assert server.ws.startswith("wss://127.0.0.1:")  # an address, as in a centre: the certificate names it
    session = dep.ada.session([dep.ada.participant("Hana")["id"]])
    args = (f"--server={server.ws}", f"--session={session['id']}", f"--token={session['display_token']}")

    untrusting = Display(tmp_path / "no-ca", *args, "--timeout=8", screenshots=False)
    status, record = untrusting.wait(timeout_s=60)
    assert "live" not in record["connection"] and "reconnecting" in record["connection"], record

    (tmp_path / "ca").mkdir()
    (tmp_path / "ca" / CA_CERT).write_bytes(ca.read_bytes())
    display = Display(
        tmp_path / "ca", *args, f"--ca=/out/{CA_CERT}", "--exit-on=msg_ended", "--timeout=60", screenshots=False
    )
    deadline = time.monotonic() + 60
    while "live" not in display.record.get("connection", []):
        assert display.proc.poll() is None and time.monotonic() < deadline, (display.record, display.errors())
        time.sleep(0.2)
    # Ended through the https server itself (its hub holds the live session), trusting only the CA.
    with httpx.Client(base_url=server.http, verify=ssl.create_default_context(cafile=str(ca))) as staff:
        token = staff.post("/api/auth/token", data={"username": "ada", "password": PASSWORD}).json()["access_token"]
        r = staff.post(f"/api/sessions/{session['id']}/end", headers={"Authorization": f"Bearer {token}"})
    assert r.status_code in (200, 204), r.text
    status, record = display.wait(timeout_s=60)
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["connection"] == ["connecting", "live", "ended"], record
