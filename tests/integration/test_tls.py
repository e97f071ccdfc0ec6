"""`taiso serve` over https, so phones on the centre's network may use their cameras."""

from __future__ import annotations

import ipaddress
import ssl
import subprocess
import sys
import time

import httpx
from cryptography import x509

from integration.serverkit import free_port
from server.tls import self_signed


def test_self_signed_certificate_is_made_once_and_names_this_machine(tmp_path) -> None:
    cert, key = self_signed(tmp_path)
    first = cert.read_bytes()
    names = x509.load_pem_x509_certificate(first).extensions.get_extension_for_class(x509.SubjectAlternativeName)
    assert "localhost" in names.value.get_values_for_type(x509.DNSName)
    assert key.stat().st_mode & 0o777 == 0o600
    assert self_signed(tmp_path) == (cert, key) and cert.read_bytes() == first  # reused, not remade


def test_the_certificate_names_the_lan_addresses_phones_use(tmp_path) -> None:
    """`hostname -I` lists the machine's addresses on its networks; phones reach the server at one of them."""
    cert, _ = self_signed(tmp_path)
    names = (
        x509.load_pem_x509_certificate(cert.read_bytes())
        .extensions.get_extension_for_class(x509.SubjectAlternativeName)
        .value
    )
    in_cert = {str(a) for a in names.get_values_for_type(x509.IPAddress)}
    lan = {
        a
        for a in subprocess.run(["hostname", "-I"], capture_output=True, text=True, check=True).stdout.split()
        if ipaddress.ip_address(a).version == 4 and not ipaddress.ip_address(a).is_loopback
    }
    assert lan, "this machine has no IPv4 network address to check against"
    assert lan & in_cert, (lan, in_cert)  # at least the default route's address (usually the only one)


def test_serve_answers_over_https(tmp_path) -> None:
    port = free_port()
    env = {"DATABASE_URL": f"sqlite:///{tmp_path}/taiso.db", "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-m", "server.cli", "serve", "--port", str(port),
                             "--tls-self-signed", str(tmp_path / "tls")], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                context = ssl.create_default_context(cafile=str(tmp_path / "tls" / "taiso-cert.pem"))
                r = httpx.get(f"https://localhost:{port}/api/templates", verify=context, timeout=5)
                break
            except (httpx.ConnectError, FileNotFoundError, ssl.SSLError):
                assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
                assert time.monotonic() < deadline, "the https server did not come up"
                time.sleep(0.5)
        assert r.status_code in (200, 401)  # the certificate verified and the API answered
        assert r.headers["strict-transport-security"].startswith("max-age=")  # over TLS only
    finally:
        proc.terminate()
        proc.wait(timeout=30)
