"""`taiso display`: start the Godot big-screen display on a centre's PC with the right options.

With no session it runs as a kiosk (docs/display.md): it shows a pairing code and staff attach it
to a session from the dashboard. Over https it needs the centre's CA certificate: on the server's
own machine that is ./taiso-tls/centre-ca.pem; elsewhere it is fetched from the server once and
kept (its fingerprint is printed, to compare with the dashboard's "Phones and tablets" page).
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import ssl
import subprocess
import sys
import urllib.request
from pathlib import Path

from server.tls import CA_CERT, fingerprint

PROJECT = Path(__file__).resolve().parents[2] / "clients" / "godot"
LOCAL_CA = Path("taiso-tls") / CA_CERT


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "display",
        help="start the big-screen display (Godot) on this PC",
        description="Start the Taiso big-screen display. Without --session it shows "
        "a pairing code: type it on the session's dashboard page.",
    )
    p.add_argument(
        "--server",
        default=None,
        help="the server's address, e.g. https://192.168.1.20:8000 (default: this machine, "
        "https when ./taiso-tls has the centre's certificate authority)",
    )
    p.add_argument("--port", type=int, default=8000, help="the server's port when --server is not given")
    p.add_argument(
        "--ca",
        type=Path,
        default=None,
        metavar="FILE",
        help="the centre's CA certificate (default: ./taiso-tls/centre-ca.pem, or fetched from the server once)",
    )
    p.add_argument("--session", type=int, default=None, help="a session id (with --token), instead of pairing")
    p.add_argument("--token", default=None, help="that session's display token")
    p.add_argument("--lang", choices=("en", "ja"), default=None, help="the display's language (default: the PC's)")
    p.add_argument("--windowed", action="store_true", help="a window instead of full screen")
    p.add_argument(
        "--godot",
        default=os.environ.get("TAISO_GODOT"),
        help="the Godot 4 program (default: $TAISO_GODOT, else godot or godot4 on the PATH)",
    )
    p.add_argument("--dry-run", action="store_true", help="print the command instead of running it")
    p.set_defaults(func=run)


def socket_url(server: str) -> str:
    """http(s):// or ws(s):// (or a bare host:port) as the display's ws(s):// address."""
    server = server.strip().rstrip("/")
    for web, ws in (("https://", "wss://"), ("http://", "ws://")):
        if server.startswith(web):
            return ws + server[len(web) :]
    return server if server.startswith(("ws://", "wss://")) else "ws://" + server


def fetch_ca(server_ws: str, into: Path) -> Path:
    """The server's CA certificate, fetched once without verifying (there is nothing to verify it
    with yet: trust on first use) and kept in `into`; staff compare the printed fingerprint."""
    target = into / CA_CERT
    if target.is_file():
        return target
    url = "https://" + server_ws[len("wss://") :] + "/centre-ca.pem"
    unverified = ssl.create_default_context()
    unverified.check_hostname, unverified.verify_mode = False, ssl.CERT_NONE
    with urllib.request.urlopen(url, context=unverified, timeout=10) as answer:  # https only
        pem = answer.read(64 * 1024)
    if b"BEGIN CERTIFICATE" not in pem:
        raise ValueError("the server did not send a certificate")
    into.mkdir(parents=True, exist_ok=True)
    target.write_bytes(pem)
    return target


def config_dir() -> Path:
    return Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "taiso"


def godot_program(chosen: str | None) -> list[str] | None:
    if chosen:
        return shlex.split(chosen)
    found = shutil.which("godot") or shutil.which("godot4")
    return [found] if found else None


def run(args: argparse.Namespace) -> int:
    local_ca = LOCAL_CA.is_file()
    server = socket_url(args.server) if args.server else (f"{'wss' if local_ca else 'ws'}://localhost:{args.port}")
    ca = args.ca
    if ca is None and server.startswith("wss://"):
        if local_ca and args.server is None:
            ca = LOCAL_CA.resolve()
        else:
            try:
                ca = fetch_ca(server, config_dir())
            except (OSError, ValueError) as exc:
                print(
                    f"error: cannot get the centre's certificate from {server} ({exc}); "
                    "check the address, or give it with --ca FILE",
                    file=sys.stderr,
                )
                return 1
        print(
            f"trusting the centre's certificate {ca} (SHA-256 {fingerprint(ca)}); it must match the "
            "dashboard's 'Phones and tablets' page",
            file=sys.stderr,
        )
    program = godot_program(args.godot)
    if program is None:
        print(
            "error: Godot 4 is not installed. Install your distribution's godot package (or Godot 4.6 "
            "from godotengine.org), or give its path with --godot",
            file=sys.stderr,
        )
        return 1
    user = [f"--server={server}"]
    if ca is not None:
        user.append(f"--ca={Path(ca).resolve()}")
    if args.session is not None:
        user += [f"--session={args.session}", f"--token={args.token or ''}"]
    if args.lang:
        user.append(f"--lang={args.lang}")
    command = [*program, "--path", str(PROJECT), *([] if args.windowed else ["--fullscreen"]), "--", *user]
    if args.dry_run:
        print(shlex.join(command))
        return 0
    return subprocess.call(command)
