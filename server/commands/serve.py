"""`taiso serve`: run the community server (FastAPI on uvicorn)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import re
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from server.settings import Settings, SettingsError

if TYPE_CHECKING:  # uvicorn and FastAPI load when the server starts, not for --help
    import uvicorn
    from fastapi import FastAPI


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "serve",
        help="run the community server",
        description="Run the Taiso server. The database (DATABASE_URL, "
        "default a SQLite file taiso.db here) is created and "
        "migrated on start.",
    )
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument(
        "--record",
        type=Path,
        metavar="DIR",
        default=None,
        help="record what phones send as keypoint streams in DIR (off by default; "
        "only participants with consent; see docs/server.md)",
    )
    p.add_argument(
        "--wait-for-db",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="retry reaching the database this long before giving up (containers)",
    )
    p.add_argument("--log-level", default="info")
    tls = p.add_argument_group("https (phones may use their cameras only over https, or on localhost)")
    tls.add_argument("--tls-cert", type=Path, metavar="FILE", help="TLS certificate (PEM)")
    tls.add_argument("--tls-key", type=Path, metavar="FILE", help="its private key (PEM)")
    tls.add_argument(
        "--tls-self-signed",
        type=Path,
        metavar="DIR",
        nargs="?",
        const=Path("taiso-tls"),
        help="make (once) and use a self-signed certificate in DIR (default ./taiso-tls); each phone accepts it once",
    )
    tls.add_argument(
        "--tls-centre-ca",
        type=Path,
        metavar="DIR",
        nargs="?",
        const=Path("taiso-tls"),
        help="make (once) this centre's certificate authority in DIR (default ./taiso-tls) and "
        "a certificate for this machine's addresses signed by it; phones, tablets and "
        "the display trust the authority once (the dashboard's 'Phones and tablets' "
        "page offers it) and then see no warning",
    )
    p.add_argument(
        "--centre",
        action="store_true",
        help="run for a centre's network: all addresses (--host 0.0.0.0) with https from the "
        "centre's certificate authority (--tls-centre-ca taiso-tls)",
    )
    p.set_defaults(func=run)


def make_server(
    app: FastAPI,
    settings: Settings,
    host: str,
    port: int,
    log_level: str = "info",
    tls: tuple[Path, Path] | None = None,
) -> uvicorn.Server:
    """uvicorn with Taiso's WebSocket limits, which tells phones and displays it is shutting down
    (and stores the exercises in progress) before uvicorn drops their sockets."""
    import uvicorn

    from server.realtime.transport import IdleClosingHttpProtocol, LimitedWebSocketProtocol

    class GracefulServer(uvicorn.Server):
        async def shutdown(self, sockets: list | None = None) -> None:
            hub = getattr(app.state, "hub", None)
            if hub is not None:
                await hub.shutdown()
            await super().shutdown(sockets)

    config = uvicorn.Config(
        app,
        host=host,
        port=port,
        log_level=log_level,
        http=IdleClosingHttpProtocol,
        ws=LimitedWebSocketProtocol,
        ws_max_size=settings.ws_max_bytes,
        ws_ping_interval=20.0,
        ws_ping_timeout=20.0,
        # compressing 30 small messages/s per phone costs more server CPU
        # than it saves on a centre's local network
        ws_per_message_deflate=False,
        timeout_graceful_shutdown=5,
        # no "server: uvicorn" banner; forwarding headers only from TAISO_TRUSTED_PROXIES
        server_header=False,
        proxy_headers=bool(settings.trusted_proxies),
        forwarded_allow_ips=settings.trusted_proxies or None,
        ssl_certfile=None if tls is None else str(tls[0]),
        ssl_keyfile=None if tls is None else str(tls[1]),
    )
    redact_join_codes(logging.getLogger("uvicorn.access"))
    return GracefulServer(config)


_JOIN_CODE = re.compile(r"(?<=code=)[^&\s]+")


class _RedactJoinCodes(logging.Filter):
    """Join links (`/join?code=…`, `/capture?code=…`) are logged with the code blanked out: a
    code lets anyone into a player's place, and logs are read and kept by more people."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(_JOIN_CODE.sub("…", a) if isinstance(a, str) else a for a in record.args)
        return True


def redact_join_codes(logger: logging.Logger) -> None:
    if not any(isinstance(f, _RedactJoinCodes) for f in logger.filters):
        logger.addFilter(_RedactJoinCodes())


def wait_and_migrate(url: str, seconds: float) -> str | None:
    """Migrate the database, retrying while it is unreachable; the last error, or None."""
    from sqlalchemy.exc import OperationalError

    from server.db.engine import migrate

    deadline = time.monotonic() + seconds
    while True:
        try:
            migrate(url)
            return None
        except OperationalError as exc:
            if time.monotonic() >= deadline:
                return str(exc.orig or exc).strip().splitlines()[0]
            time.sleep(1.0)


def addresses_text(host: str, port: int, https: bool) -> str:
    """What staff need to read at start: the addresses the dashboard and phones open."""
    from server.tls import lan_urls

    urls = lan_urls(host, port, https)
    lines = ["Open the dashboard at " + " or ".join(f"{u}/dashboard" for u in urls)]
    lines += [f"Phones join at {urls[0]}/capture (the big screen shows their codes)"]
    if not https and not host.startswith("127.") and host != "localhost":
        lines += ["Phones can use their cameras only over https: start with --centre (docs/centre-guide.md)"]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=args.log_level.upper())
    try:
        settings = Settings.from_env()
    except SettingsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from server.app import create_app

    problem = wait_and_migrate(settings.database_url, args.wait_for_db)
    if problem is not None:
        print(f"error: cannot reach the database ({problem}); check DATABASE_URL", file=sys.stderr)
        return 1
    if args.record is not None:
        settings = dataclasses.replace(settings, record_dir=args.record)
    if args.centre:
        args.host = "0.0.0.0"
        args.tls_centre_ca = args.tls_centre_ca or Path("taiso-tls")
    tls = None
    if args.tls_centre_ca is not None:
        from server.tls import CA_CERT, centre_certificate, fingerprint

        tls = centre_certificate(args.tls_centre_ca)
        ca = args.tls_centre_ca / CA_CERT
        settings = dataclasses.replace(settings, centre_ca=ca.resolve())
        print(f"https with the centre's certificate authority {ca} (SHA-256 {fingerprint(ca)})", file=sys.stderr)
    elif args.tls_self_signed is not None:
        from server.tls import self_signed

        tls = self_signed(args.tls_self_signed)
        print(f"https with a self-signed certificate: {tls[0]}", file=sys.stderr)
    elif args.tls_cert or args.tls_key:
        if not (args.tls_cert and args.tls_key and args.tls_cert.is_file() and args.tls_key.is_file()):
            print("error: --tls-cert and --tls-key must both name readable PEM files", file=sys.stderr)
            return 2
        tls = (args.tls_cert, args.tls_key)
    server = make_server(create_app(settings), settings, args.host, args.port, args.log_level, tls)
    print(addresses_text(args.host, args.port, tls is not None), file=sys.stderr)
    with contextlib.suppress(KeyboardInterrupt):  # uvicorn re-raises Ctrl-C after shutting down
        server.run()
    return 0
