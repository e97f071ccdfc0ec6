"""The `taiso` command line. Each subcommand lives in its own module under server/commands/."""

from __future__ import annotations

import argparse
import importlib
import sys

# Module names under server.commands; each defines `register(subparsers)` which adds its parser
# and sets `func` (called with the parsed args, returns an exit status).
COMMANDS = (
    "estimate",
    "score",
    "synth",
    "serve",
    "admin",
    "replay",
    "detect",
    "models",
    "import_cmd",
    "boccia",
    "display",
    "depth",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="taiso",
        description="Taiso: group exercise games for older adults (pose estimation, game server).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"server.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
