"""`taiso estimate STREAM [-o OUT]`: joint angles and 3D arm joints for every frame and person."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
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
    p.add_argument(
        "--projection",
        choices=("auto", "orthographic", "perspective"),
        default="auto",
        help="camera model: perspective, with the stream's intrinsics or else a typical phone's "
        "(auto, the default); orthographic: the scaled orthographic fit",
    )
    p.add_argument(
        "--guide", metavar="TEMPLATE", choices=template_names(), help="follow this exercise template with DTW-SSGA"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (same input + seed = same output)")
    p.add_argument(
        "--smooth",
        type=float,
        metavar="SECONDS",
        help="one camera: average each frame's angles and joints with the person's frames this far "
        "before and after it (default: 0.067, two frames either side at 30 fps; 0: off)",
    )
    p.add_argument(
        "--single-view",
        action="store_true",
        help="estimate every camera on its own even when the stream has two or more",
    )
    p.add_argument(
        "--calibration",
        type=Path,
        metavar="FILE",
        help="camera calibration (anipose/Pose2Sim TOML) instead of self-calibration (two or more "
        "cameras; cameras matched by name, else in order)",
    )
    p.add_argument(
        "--height",
        type=float,
        metavar="METRES",
        help="the subject's height, e.g. 1.62: self-calibration takes its metric scale from the limb "
        "lengths of this height (default: the body proportions of a 1.60 m adult; standard error says "
        "which)",
    )
    p.add_argument(
        "--person",
        type=int,
        metavar="N",
        help="the person (the output's 'person' number) whose keypoints calibrate the cameras "
        "(default: the one the reference camera sees longest and largest)",
    )


def options_from(args: argparse.Namespace) -> EstimationOptions:
    from server.estimation.body_measures import BodyMeasures
    from server.estimation.optimisers import SSGAConfig
    from server.estimation.stream_estimation import EstimationOptions

    if args.agents < 2 or args.iterations < 0:
        raise SystemExit("taiso: --agents must be at least 2 and --iterations at least 0")
    body = None
    if args.height is not None:
        try:
            body = BodyMeasures.from_height(args.height)
        except ValueError as exc:
            raise SystemExit(f"taiso: --height: {exc} (give metres, e.g. 1.62)") from None
    if args.person is not None and args.person < 0:
        raise SystemExit("taiso: --person must be 0 or more")
    smooth = EstimationOptions.smooth if args.smooth is None else args.smooth
    if not 0 <= smooth <= 1:
        raise SystemExit("taiso: --smooth must be between 0 and 1 (seconds)")
    return EstimationOptions(ssga=SSGAConfig(agents=args.agents, iterations=args.iterations),
                             projection=args.projection, template=args.guide, seed=args.seed,
                             body=body, person=args.person, smooth=smooth)  # fmt: skip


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


MOSTLY_BACKS = 0.5  # share of the records with angles that are of people's backs, above which stderr says so


class AngleCheck:
    """Counts the records with angles and the most common reason of those without: a stream that
    gives no angles at all is a failure, said on stderr (a silent exit 0 looked like success).
    A stream whose angles are mostly of people's backs says so too: one camera is least sure of
    those (docs/estimation.md, issue 15 round 5), and a researcher should know before trusting them."""

    def __init__(self, on_record) -> None:
        self.on_record = on_record
        self.with_angles = 0
        self.facing_away = 0
        self.reasons: Counter[str] = Counter()

    def __call__(self, rec: dict) -> None:
        if "angles" in rec:
            self.with_angles += 1
            self.facing_away += rec.get("problem") == "facing_away"
        else:
            self.reasons[f"{rec.get('status')}/{rec.get('problem', '-')}"] += 1
        self.on_record(rec)

    def verdict(self, stream: Path) -> int:
        if self.with_angles:
            if self.facing_away >= MOSTLY_BACKS * self.with_angles:
                print(f"taiso: {stream}: {self.facing_away} of {self.with_angles} records with angles show a person "
                      "with their back to the camera (problem facing_away); one camera is least sure of those "
                      "angles: film people from the front", file=sys.stderr)  # fmt: skip
            return 0
        if not self.reasons:
            print(f"taiso: {stream}: no angles: the stream has no frames with people", file=sys.stderr)
        else:
            seen = ", ".join(f"{why} in {n} record(s)" for why, n in self.reasons.most_common(3))
            print(f"taiso: {stream}: no angles in any frame ({seen}); docs/estimate-output.md lists "
                  "the statuses and problems", file=sys.stderr)  # fmt: skip
        return 1


def run_estimation(args: argparse.Namespace, on_record) -> int:
    """Shared by estimate and score: stream the file through the estimator; 1 when no frame gave
    angles (with the reason on stderr)."""
    check = AngleCheck(on_record)
    code = _run_estimation(args, check)
    return check.verdict(args.stream) if code == 0 else code


def _run_estimation(args: argparse.Namespace, on_record) -> int:
    from server.estimation.stream_estimation import estimate_lines
    from server.protocol.stream import LineIssue, StreamError, open_stream

    if not args.stream.is_file():
        print(f"taiso: {args.stream}: no such file", file=sys.stderr)
        return 2
    options = options_from(args)
    progress = Progress(args.stream, getattr(args, "progress", False) or sys.stderr.isatty())
    issues = 0
    try:
        header, items = open_stream(args.stream, progress.update)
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
        "each camera's status is reported on standard error (docs/multiview.md). Self-calibration "
        "uses one person, the subject (--person, else the one seen longest and largest), rejects "
        "implausible focal lengths (saying what it fell back to), weighs undeclared focal lengths with a "
        "weak prior for phones' video (0.68 x the image diagonal; declared intrinsics are kept), and "
        "takes the metric scale from "
        "the subject's --height, else from body-proportion priors (standard error says which). "
        "No T-pose is needed: limb lengths come from a T-pose when one is held, else from the "
        "stream itself (each record's body_source says which). Writes one JSON line per frame and "
        "person (docs/estimate-output.md); exits 1, saying why on standard error, when no frame "
        "gave angles.",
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
