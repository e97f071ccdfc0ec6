"""A self-signed TLS certificate for a centre's server, so phones on the local network may use
their cameras (browsers allow the camera only on https:// or localhost).

The certificate names this machine's host name and local IP addresses; phones show a warning the
first time (the staff accept it once per phone). A certificate from a real authority (or the
centre's own, e.g. made with mkcert) is better: give it to `taiso serve --tls-cert/--tls-key`.
"""

from __future__ import annotations

import contextlib
import datetime
import ipaddress
import socket
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID


def local_addresses() -> list[str]:
    """This machine's IP addresses as the local network sees them (best effort, no traffic sent)."""
    found = {"127.0.0.1"}
    with contextlib.suppress(OSError):
        found.update(info[4][0] for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET))
    # The host name often resolves to 127.0.1.1 only; the address of the default route is the one
    # phones on the LAN use. Connecting a UDP socket picks it without sending anything.
    with contextlib.suppress(OSError), socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.connect(("192.0.2.1", 9))  # TEST-NET-1: never routed, but it selects the outgoing interface
        found.add(probe.getsockname()[0])
    return sorted(found)


def self_signed(folder: Path, days: int = 825) -> tuple[Path, Path]:
    """(certificate, key) in `folder`, made on first use and reused afterwards."""
    cert_path, key_path = folder / "taiso-cert.pem", folder / "taiso-key.pem"
    if cert_path.is_file() and key_path.is_file():
        return cert_path, key_path
    folder.mkdir(parents=True, exist_ok=True)
    key = ec.generate_private_key(ec.SECP256R1())
    host = socket.gethostname()
    names = [x509.DNSName(host), x509.DNSName("localhost")]
    names += [x509.IPAddress(ipaddress.ip_address(a)) for a in local_addresses()]
    now = datetime.datetime.now(datetime.UTC)
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"Taiso server {host}")])
    cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.SubjectAlternativeName(names), critical=False)
            .sign(key, hashes.SHA256()))  # fmt: skip
    key_path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                           serialization.NoEncryption()))  # fmt: skip
    key_path.chmod(0o600)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert_path, key_path
