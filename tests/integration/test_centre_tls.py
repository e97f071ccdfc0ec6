"""The centre's own certificate authority (server/tls.py, `taiso serve --centre`): made once, a
server certificate for this machine's addresses that a client trusting only the CA accepts, the
CA offered at /centre-ca.crt, and the addresses people should open printed at start."""

from __future__ import annotations

import datetime
import ssl
import subprocess
import sys
import time
from pathlib import Path

import httpx
from cryptography import x509
from cryptography.hazmat.primitives import serialization

from integration.serverkit import free_port
from server.tls import CA_CERT, SERVER_CERT, centre_ca, centre_certificate, fingerprint, lan_urls

ROOT = Path(__file__).resolve().parents[2]


def _sans(path) -> set[str]:
    cert = x509.load_pem_x509_certificate(path.read_bytes())
    return {str(v.value) for v in cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value}


def test_ca_is_made_once_and_signs_a_certificate_for_the_addresses(tmp_path) -> None:
    cert, key = centre_certificate(tmp_path, ["taiso-pc", "192.168.1.20"])
    ca_bytes = (tmp_path / CA_CERT).read_bytes()
    ca = x509.load_pem_x509_certificate(ca_bytes)
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    server = x509.load_pem_x509_certificate(cert.read_bytes())
    server.verify_directly_issued_by(ca)  # raises unless the CA signed it
    assert not server.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert _sans(cert) == {"taiso-pc", "192.168.1.20"}
    assert server.not_valid_after_utc - server.not_valid_before_utc <= datetime.timedelta(days=398)
    assert key.stat().st_mode & 0o777 == 0o600 and (tmp_path / "centre-ca-key.pem").stat().st_mode & 0o777 == 0o600
    first = cert.read_bytes()
    assert centre_certificate(tmp_path, ["taiso-pc", "192.168.1.20"]) == (cert, key)
    assert cert.read_bytes() == first  # same names: kept
    centre_certificate(tmp_path, ["taiso-pc", "192.168.1.31"])  # the router gave a new address
    assert _sans(cert) == {"taiso-pc", "192.168.1.31"}
    x509.load_pem_x509_certificate(cert.read_bytes()).verify_directly_issued_by(ca)
    assert (tmp_path / CA_CERT).read_bytes() == ca_bytes  # the phones keep trusting the same CA
    assert centre_ca(tmp_path)[0] == ca
    assert len(fingerprint(tmp_path / CA_CERT).split(":")) == 32


def test_lan_urls_name_reachable_addresses_not_the_wildcard() -> None:
    assert lan_urls("192.168.1.20", 8000, True) == ["https://192.168.1.20:8000"]
    urls = lan_urls("0.0.0.0", 8443, True)
    assert urls and all(u.startswith("https://") and "0.0.0.0" not in u for u in urls)
    assert lan_urls("127.0.0.1", 8000, False) == ["http://127.0.0.1:8000"]


def test_serve_centre_is_trusted_through_the_ca_and_offers_it(tmp_path) -> None:
    port = free_port()
    env = {
        "DATABASE_URL": f"sqlite:///{tmp_path}/taiso.db",
        "PATH": "/usr/bin:/bin",
        "HOME": str(tmp_path),
        "TAISO_ESTIMATION_PROCESSES": "0",
        "PYTHONPATH": str(ROOT),
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--centre"],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    ca_path = tmp_path / "taiso-tls" / CA_CERT
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                context = ssl.create_default_context(cafile=str(ca_path))  # only the CA, not the server's cert
                r = httpx.get(f"https://127.0.0.1:{port}/centre-ca.crt", verify=context, timeout=5)
                break
            except (httpx.ConnectError, FileNotFoundError, ssl.SSLError):
                assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
                assert time.monotonic() < deadline, "the https server did not come up"
                time.sleep(0.5)
        assert r.status_code == 200 and r.headers["content-type"] == "application/x-x509-ca-cert"
        ca = x509.load_pem_x509_certificate(ca_path.read_bytes())
        assert r.content == ca.public_bytes(serialization.Encoding.DER)
        assert _sans(tmp_path / "taiso-tls" / SERVER_CERT) >= {"127.0.0.1", "localhost"}
    finally:
        proc.terminate()
        out = proc.communicate(timeout=30)[0]
    lines = [line for line in out.splitlines() if "dashboard at" in line or "Phones join" in line]
    assert len(lines) == 2, out
    assert all("https://" in line and "0.0.0.0" not in line for line in lines), lines
    assert fingerprint(ca_path) in out


def test_without_a_ca_the_download_is_absent(tmp_path) -> None:
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.settings import Settings

    with TestClient(create_app(Settings(database_url=f"sqlite:///{tmp_path}/t.db"))) as client:
        assert client.get("/centre-ca.crt").status_code == 404
