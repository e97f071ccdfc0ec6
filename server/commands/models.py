"""`taiso models build|status`: build the ONNX pose models into the cache, or check them."""

from __future__ import annotations

import argparse
import sys

from server import models


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("models", help="build or check the ONNX pose models")
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    build = sub.add_parser("build", help="convert the models into the cache (idempotent)")
    build.add_argument(
        "--record",
        action="store_true",
        help="write this build's hashes to checksums.json instead of checking them",
    )
    build.set_defaults(func=run_build)
    status = sub.add_parser("status", help="list the models and whether they are intact")
    status.add_argument("-q", "--quiet", action="store_true", help="print nothing; exit status only")
    status.set_defaults(func=run_status)


def run_build(args: argparse.Namespace) -> int:
    from server.models.build import BuildError, build

    try:
        build(record=args.record)
    except BuildError as exc:
        print(f"taiso models build: {exc}", file=sys.stderr)
        return 1
    return 0


def run_status(args: argparse.Namespace) -> int:
    files = models.status()
    if not args.quiet:
        print(f"models in {models.model_dir()}")
        for f in files:
            print(f"  {f.name:34s} {f.state}")
        report = models.build_report()
        if report:
            for name, entry in sorted(report.items()):
                worst = max(entry["max_abs_diff"].values())
                print(f"  {name}: max |ONNX - TFLite| {worst:.2e} on the build's check inputs")
    ok = all(f.state == "ok" for f in files)
    if not ok and not args.quiet:
        print("run `taiso models build` to build the missing or modified files")
    return 0 if ok else 1
