"""`taiso import openpose DIR [DIR ...] -o STREAM [--calibration FILE]`.

Converts per-camera OpenPose JSON folders into one multi-camera keypoint stream. A calibration
file (anipose / Pose2Sim TOML) replaces self-calibration; one that does not parse is reported
and the import goes on without it (the estimator will self-calibrate).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from server.estimation.importers.calibration_toml import CalibrationFileError, read_calibration
from server.estimation.importers.openpose import OpenPoseError, import_openpose
from server.protocol.stream import write_stream


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 1920x1080, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError("width and height must be positive")
    return w, h


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("import", help="convert other pose tools' output into a stream")
    kinds = parser.add_subparsers(dest="kind", required=True, metavar="FORMAT")
    op = kinds.add_parser("openpose", help="OpenPose JSON folders, one per camera")
    op.add_argument("folders", nargs="+", type=Path, metavar="DIR")
    op.add_argument("-o", "--output", type=Path, required=True, metavar="STREAM")
    op.add_argument("--calibration", type=Path, metavar="FILE", help="anipose/Pose2Sim TOML")
    op.add_argument("--fps", type=float, default=30.0, help="frame rate of the videos (default 30)")
    op.add_argument("--size", type=_size, metavar="WxH", help="image size when there is no calibration")
    op.set_defaults(func=run_openpose)


def run_openpose(args: argparse.Namespace) -> int:
    calibration = None
    if args.calibration is not None:
        try:
            calibration = read_calibration(args.calibration)
        except CalibrationFileError as exc:
            print(
                f"calibration_unusable: {args.calibration}: {exc}; importing without it "
                "(cameras will be self-calibrated)",
                file=sys.stderr,
            )
        else:
            if len(calibration) != len(args.folders):
                print(
                    f"calibration_mismatch: {args.calibration} has {len(calibration)} cameras for "
                    f"{len(args.folders)} folders; importing without it",
                    file=sys.stderr,
                )
                calibration = None
    if args.fps <= 0:
        print("error: --fps must be positive", file=sys.stderr)
        return 2
    size = args.size
    if calibration is None and size is None:
        print(
            "error: OpenPose does not record the image size: give --size WxH or a calibration",
            file=sys.stderr,
        )
        return 2
    try:
        header, frames, skipped = import_openpose(args.folders, args.fps, size, calibration)
    except OpenPoseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for item in skipped:
        print(f"skipped {item.path}: {item.reason}", file=sys.stderr)
    write_stream(args.output, header, frames)
    cams = ", ".join(c.id for c in header.cameras)
    print(
        f"wrote {args.output}: {len(frames)} frames from {len(header.cameras)} cameras ({cams})"
        + (" with calibration" if calibration else "")
    )
    return 0
