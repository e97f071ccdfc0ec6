"""`taiso estimate STREAM [-o OUT]`: joint angles and 3D arm joints for every frame and person."""

from __future__ import annotations

import argparse
import sys
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING

from server.commands import strict_json
from server.commands.template_names import template_names

if TYPE_CHECKING:  # the estimator (scipy, numba, OpenCV) loads when it runs, not for --help
    from server.estimation.stream_estimation import EstimationOptions


def add_estimation_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("stream", type=Path, help="keypoint stream (JSON Lines, docs/stream-format.md)")
    p.add_argument("--agents", type=int, default=300, help="SSGA population size (default: 300)")
    p.add_argument("--iterations", type=int, default=900, help="SSGA iterations per frame (default: 900)")
    p.add_argument("--projection", choices=("auto", "orthographic", "perspective"), default="auto",
                   help="camera model: perspective when the stream has intrinsics (auto, the default)")
    p.add_argument("--guide", metavar="TEMPLATE", choices=template_names(),
                   help="follow this exercise template with DTW-SSGA")
    p.add_argument("--seed", type=int, default=0, help="random seed (same input + seed = same output)")
    p.add_argument("--single-view", action="store_true",
                   help="estimate every camera on its own even when the stream has two or more")
    p.add_argument("--calibration", type=Path, metavar="FILE",
                   help="camera calibration (anipose/Pose2Sim TOML) instead of self-calibration (two or more "
                   "cameras; cameras matched by name, else in order)")


def options_from(args: argparse.Namespace) -> EstimationOptions:
    from server.estimation.optimisers import SSGAConfig
    from server.estimation.stream_estimation import EstimationOptions

    if args.agents < 2 or args.iterations < 0:
        raise SystemExit("taiso: --agents must be at least 2 and --iterations at least 0")
    return EstimationOptions(ssga=SSGAConfig(agents=args.agents, iterations=args.iterations),
                             projection=args.projection, template=args.guide, seed=args.seed)  # fmt: skip


class Progress:
    """A one-line progress meter on stderr, by bytes of the input read."""

    def __init__(self, path: Path, enabled: bool):
        self.total = max(1, path.stat().st_size)
        self.enabled = enabled
        self.last = -1

    def update(self, done_bytes: int) -> None:
        pct = min(100, 100 * done_bytes // self.total)
        if self.enabled and pct != self.last:
            self.last = pct
            print(f"\restimating… {pct:3d}%", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)


def run_estimation(args: argparse.Namespace, on_record) -> int:
    """Shared by estimate and score: stream the file through the estimator."""
    from server.estimation.stream_estimation import estimate_lines
    from server.protocol.stream import LineIssue, StreamError, iter_stream

    if not args.stream.is_file():
        print(f"taiso: {args.stream}: no such file", file=sys.stderr)
        return 2
    options = options_from(args)
    progress = Progress(args.stream, getattr(args, "progress", False) or sys.stderr.isatty())
    issues = 0
    try:
        items = iter_stream(args.stream, progress.update)
        header = next(items)
        if len(header.cameras) > 1 and not args.single_view:
            progress.close()
            return _run_all_views(args, options, on_record)
        for item in estimate_lines(header, items, options):
            if isinstance(item, LineIssue):
                issues += 1
                print(f"taiso: {args.stream} line {item.line}: skipped: {item.reason}", file=sys.stderr)
                continue
            on_record(item)
    except StreamError as exc:
        progress.close()
        print(f"taiso: {args.stream} line {exc.line}: {exc.reason}", file=sys.stderr)
        return 2
    except ValueError as exc:
        progress.close()
        print(f"taiso: {exc}", file=sys.stderr)
        return 2
    progress.close()
    if issues:
        print(f"taiso: {issues} line(s) skipped", file=sys.stderr)
    return 0


def _run_all_views(args: argparse.Namespace, options, on_record) -> int:
    """Two or more cameras: the whole stream at once through the multi-view estimator; its
    issues (each camera's status among them) go to standard error."""
    from server.estimation.importers.calibration_toml import CalibrationFileError, cameras_by_id, read_calibration
    from server.estimation.multiview.estimate import MultiviewIssue
    from server.estimation.stream_estimation import estimate_all_views
    from server.protocol.stream import read_stream

    stream = read_stream(args.stream)
    for issue in stream.issues:
        print(f"taiso: {args.stream} line {issue.line}: skipped: {issue.reason}", file=sys.stderr)
    calibration = None
    if args.calibration is not None:
        try:
            calibration = cameras_by_id([c.id for c in stream.header.cameras], read_calibration(args.calibration))
        except (OSError, CalibrationFileError) as exc:
            print(f"taiso: {args.calibration}: {exc}; falling back to self-calibration", file=sys.stderr)
    for item in estimate_all_views(stream, options, calibration):
        if isinstance(item, MultiviewIssue):
            print(f"taiso: {item.code}: {item.message}", file=sys.stderr)
        else:
            on_record(item)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "estimate",
        help="estimate arm joint angles and 3D arm joints from a keypoint stream",
        description="Estimate both arms' joint angles (radians, SPEC §2 order) and the 3D positions "
        "of shoulders, elbows and wrists for every frame and person of a keypoint stream. With two "
        "or more cameras, every camera that calibrates (self-calibration, or --calibration) corrects "
        "the others' bad keypoints and the joints are triangulated from all views that see them; "
        "each camera's status is reported on standard error (docs/multiview.md). Writes one JSON "
        "line per frame and person (docs/estimate-output.md).",
    )
    add_estimation_arguments(p)
    p.add_argument("-o", "--output", type=Path, help="output file (default: standard output)")
    p.add_argument("--progress", action="store_true", help="show progress even when not on a terminal")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if args.output is not None and args.output.resolve() == args.stream.resolve():
        print("taiso: the output would overwrite the input stream", file=sys.stderr)
        return 2
    target = open(args.output, "w", encoding="utf-8") if args.output else nullcontext(sys.stdout)  # noqa: SIM115
    with target as out:
        return run_estimation(args, lambda rec: out.write(strict_json.dumps(rec) + "\n"))
