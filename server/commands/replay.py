"""`taiso replay STREAM --url ws://…/ws/capture --code JOIN`: play a recorded stream as a phone."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "replay",
        help="play a recorded keypoint stream to a server",
        description="Send a recorded stream to /ws/capture as a phone would (one connection per camera of the stream).",
    )
    p.add_argument("stream", type=Path)
    p.add_argument(
        "--url",
        default="ws://127.0.0.1:8000/ws/capture",
        help="the server's capture socket, ws:// or wss:// (default %(default)s)",
    )
    p.add_argument("--code", required=True, help="the player's 6-digit join code")
    p.add_argument("--player", type=int, default=None, help="player slot (checked by the server)")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument(
        "--speed", type=float, default=1.0, help="1 = real time, 4 = four times faster, 0 = as fast as possible"
    )
    pace.add_argument(
        "--lockstep",
        action="store_true",
        help="send each frame after the previous one was acknowledged (no drops), at most 80 a second "
        "(under the server's message-rate limit)",
    )
    p.add_argument("--stay", action="store_true", help="do not send 'leave' at the end")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import asyncio

    from server.protocol.stream import StreamError
    from server.realtime.phone_client import ReplayError, replay

    try:
        report = asyncio.run(
            replay(
                args.stream,
                args.url,
                args.code,
                speed=args.speed,
                lockstep=args.lockstep,
                player=args.player,
                leave=not args.stay,
            )
        )
    except (ReplayError, StreamError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(
        f"sent {report.sent}, acknowledged {report.acked}, dropped by the server "
        f"{report.dropped}, skipped lines {report.skipped_lines}"
    )
    if report.statuses:
        print("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(report.statuses.items())))
    if report.errors:
        print("errors: " + ", ".join(sorted(set(report.errors))))
    return 0
