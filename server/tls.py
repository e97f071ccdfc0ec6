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
        found.update(str(info[4][0]) for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET))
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
    names: list[x509.GeneralName] = [x509.DNSName(host), x509.DNSName("localhost")]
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


# ---- A certificate authority of the centre's own ---------------------------------------------
# Phones, tablets and the display PC trust this CA once (the dashboard offers it, docs/server.md);
# every server certificate it signs is then trusted without a warning, also when the server's
# addresses change and a new one is made.
CA_CERT, CA_KEY = "centre-ca.pem", "centre-ca-key.pem"
SERVER_CERT, SERVER_KEY = "server-cert.pem", "server-key.pem"


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))  # fmt: skip
    path.chmod(0o600)


def centre_ca(folder: Path, name: str = "", days: int = 3650) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    """The centre's CA in `folder`, made on first use and kept (re-making it would mean
    installing it again on every phone)."""
    cert_path, key_path = folder / CA_CERT, folder / CA_KEY
    if cert_path.is_file() and key_path.is_file():
        stored = serialization.load_pem_private_key(key_path.read_bytes(), None)
        if not isinstance(stored, ec.EllipticCurvePrivateKey):
            raise ValueError(
                f"{key_path} is not an elliptic-curve key (Taiso's CA key is one); move it away and a new CA is made"
            )
        return x509.load_pem_x509_certificate(cert_path.read_bytes()), stored
    folder.mkdir(parents=True, exist_ok=True)
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name(
        [
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, "Taiso"),
            x509.NameAttribute(NameOID.COMMON_NAME, f"Taiso centre {name or socket.gethostname()}"),
        ]
    )
    now = datetime.datetime.now(datetime.UTC)
    cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                         content_commitment=False, key_encipherment=False,
                                         data_encipherment=False, key_agreement=False,
                                         encipher_only=False, decipher_only=False), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .sign(key, hashes.SHA256()))  # fmt: skip
    _write_key(key_path, key)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert, key


def _names(hosts: list[str]) -> list[x509.GeneralName]:
    names: list[x509.GeneralName] = []
    for host in dict.fromkeys(hosts):
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return names


def centre_certificate(folder: Path, hosts: list[str] | None = None, days: int = 397) -> tuple[Path, Path]:
    """(certificate, key) for this server, signed by the centre's CA, naming `hosts` (default: this
    machine's host name, localhost and its addresses). Re-made when the names change (a new
    address from the router) or it is about to expire; the CA stays. 397 days: the longest
    validity Apple's devices accept for a server certificate."""
    hosts = hosts or [socket.gethostname(), "localhost", *local_addresses()]
    wanted = _names(hosts)
    cert_path, key_path = folder / SERVER_CERT, folder / SERVER_KEY
    ca_cert, ca_key = centre_ca(folder)
    now = datetime.datetime.now(datetime.UTC)
    if cert_path.is_file() and key_path.is_file():
        old = x509.load_pem_x509_certificate(cert_path.read_bytes())
        sans = old.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        if (
            set(sans) == set(wanted)
            and old.issuer == ca_cert.subject
            and old.not_valid_after_utc - now > datetime.timedelta(days=30)
        ):
            return cert_path, key_path
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"Taiso server {socket.gethostname()}")])
    cert = (x509.CertificateBuilder().subject_name(subject).issuer_name(ca_cert.subject)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.SubjectAlternativeName(wanted), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
            .sign(ca_key, hashes.SHA256()))  # fmt: skip
    _write_key(key_path, key)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    return cert_path, key_path


def fingerprint(cert_path: Path) -> str:
    """SHA-256 of a certificate as staff compare it on a phone's settings screen (AB:CD:…)."""
    cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
    return ":".join(f"{b:02X}" for b in cert.fingerprint(hashes.SHA256()))


def lan_urls(host: str, port: int, https: bool) -> list[str]:
    """The addresses people should type or scan: for a server on all addresses (0.0.0.0) this
    machine's LAN addresses, which a phone can reach, rather than 0.0.0.0, which it cannot."""
    scheme = "https" if https else "http"
    if host in ("0.0.0.0", "::", ""):
        hosts = [a for a in local_addresses() if not a.startswith("127.")] or ["127.0.0.1"]
    else:
        hosts = [host]
    return [f"{scheme}://{h}:{port}" if ":" not in h else f"{scheme}://[{h}]:{port}" for h in hosts]
