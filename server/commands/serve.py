"""`taiso serve`: run the community server (FastAPI on uvicorn)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import sys
import time
from pathlib import Path

import uvicorn
from fastapi import FastAPI

from server.settings import Settings


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="run the community server",
                              description="Run the Taiso server. The database (DATABASE_URL, "
                                          "default a SQLite file taiso.db here) is created and "
                                          "migrated on start.")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--record", type=Path, metavar="DIR", default=None,
                   help="record what phones send as keypoint streams in DIR (off by default; "
                        "only participants with consent; see docs/server.md)")
    p.add_argument("--wait-for-db", type=float, default=0.0, metavar="SECONDS",
                   help="retry reaching the database this long before giving up (containers)")
    p.add_argument("--log-level", default="info")
    p.set_defaults(func=run)


def make_server(app: FastAPI, settings: Settings, host: str, port: int,
                log_level: str = "info") -> uvicorn.Server:
    """uvicorn with Taiso's WebSocket limits, which tells phones and displays it is shutting down
    (and stores the exercises in progress) before uvicorn drops their sockets."""
    config = uvicorn.Config(app, host=host, port=port, log_level=log_level,
                            ws="websockets-sansio", ws_max_size=settings.ws_max_bytes,
                            ws_ping_interval=20.0, ws_ping_timeout=20.0,
                            # compressing 30 small messages/s per phone costs more server CPU
                            # than it saves on a centre's local network
                            ws_per_message_deflate=False, timeout_graceful_shutdown=5)
    return _GracefulServer(app, config)


class _GracefulServer(uvicorn.Server):
    def __init__(self, app: FastAPI, config: uvicorn.Config) -> None:
        super().__init__(config)
        self._app = app

    async def shutdown(self, sockets: list | None = None) -> None:
        hub = getattr(self._app.state, "hub", None)
        if hub is not None:
            await hub.shutdown()
        await super().shutdown(sockets)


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


def run(args: argparse.Namespace) -> int:
    from server.app import create_app

    logging.basicConfig(level=args.log_level.upper())
    settings = Settings.from_env()
    problem = wait_and_migrate(settings.database_url, args.wait_for_db)
    if problem is not None:
        print(f"error: cannot reach the database ({problem}); check DATABASE_URL",
              file=sys.stderr)
        return 1
    if args.record is not None:
        settings = dataclasses.replace(settings, record_dir=args.record)
    server = make_server(create_app(settings), settings, args.host, args.port, args.log_level)
    with contextlib.suppress(KeyboardInterrupt):  # uvicorn re-raises Ctrl-C after shutting down
        server.run()
    return 0
