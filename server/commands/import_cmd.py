"""`taiso import openpose DIR [DIR ...] -o STREAM [--calibration FILE] [--layout NAME] [--fps N]`.

Converts per-camera OpenPose-format JSON folders (OpenPose, or Pose2Sim's RTMPose output) into
one multi-camera keypoint stream. A calibration file (anipose / Pose2Sim TOML) replaces
self-calibration; its cameras are matched to the folders by name (a subset of its cameras is
fine), else in order when the counts agree. One that does not parse or match is reported and the
import goes on without it (the estimator will self-calibrate).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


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
    op = kinds.add_parser(
        "openpose", help="OpenPose-format JSON folders, one per camera (OpenPose, Pose2Sim/RTMPose)",
        description="Convert OpenPose-format JSON folders (one per camera) into one keypoint stream. "
                    "Layouts: OpenPose BODY_25, BODY_25B, COCO (18 points); RTMPose HALPE_26, COCO_133, "
                    "COCO_17. The layout, frame rate and image size are read from the data and from the "
                    "videos next to the folders where they can be; otherwise give them.")  # fmt: skip
    op.add_argument("folders", nargs="+", type=Path, metavar="DIR")
    op.add_argument("-o", "--output", type=Path, required=True, metavar="STREAM")
    op.add_argument(
        "--calibration",
        type=Path,
        metavar="FILE",
        help="anipose/Pose2Sim TOML; cameras matched to the folders by name (cam01_json = cam_01)",
    )
    op.add_argument(
        "--layout",
        metavar="NAME",
        help="keypoint layout when the data cannot tell (BODY_25 or BODY_25B); checked when given",
    )
    op.add_argument(
        "--fps", type=float, help="frame rate (default: read from the videos next to the folders; needed without them)"
    )
    op.add_argument(
        "--size", type=_size, metavar="WxH", help="image size when neither a calibration nor the videos give it"
    )
    op.set_defaults(func=run_openpose)


def _calibration_for(args: argparse.Namespace, ids: list[str]):  # list[CalibratedCamera] | None
    from server.estimation.importers.calibration_toml import CalibrationFileError, match_by_name, read_calibration

    try:
        calibrated = read_calibration(args.calibration)
    except CalibrationFileError as exc:
        print(f"calibration_unusable: {args.calibration}: {exc}; importing without it "
              "(cameras will be self-calibrated)", file=sys.stderr)  # fmt: skip
        return None
    named = match_by_name(ids, calibrated)
    if named is not None:
        return [named[i] for i in ids]
    names = ", ".join(c.name for c in calibrated)
    if len(calibrated) == len(ids):
        print(f"calibration_by_order: the folders' names do not match the calibration's cameras ({names}); "
              "matched in order", file=sys.stderr)  # fmt: skip
        return calibrated
    print(f"calibration_mismatch: the folders ({', '.join(ids)}) do not match the calibration's cameras "
          f"({names}) by name; importing without it", file=sys.stderr)  # fmt: skip
    return None


def run_openpose(args: argparse.Namespace) -> int:
    from server.estimation.importers.openpose import MissingInfo, OpenPoseError, camera_id, import_openpose
    from server.protocol.stream import write_stream

    if args.fps is not None and args.fps <= 0:
        print("error: --fps must be positive", file=sys.stderr)
        return 2
    calibration = None
    if args.calibration is not None:
        calibration = _calibration_for(args, [camera_id(f) for f in args.folders])
    try:
        header, frames, skipped, notes = import_openpose(args.folders, args.fps, args.size, calibration, args.layout)
    except OpenPoseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, MissingInfo) else 1
    for note in notes:
        print(note, file=sys.stderr)
    for item in skipped:
        print(f"skipped {item.path}: {item.reason}", file=sys.stderr)
    try:
        write_stream(args.output, header, frames)
    except OSError as exc:
        print(f"error: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    cams = ", ".join(c.id for c in header.cameras)
    layouts = ", ".join(sorted(set(header.meta["layouts"].values())))
    print(
        f"wrote {args.output}: {len(frames)} frames from {len(header.cameras)} cameras ({cams}), "
        f"{layouts} at {header.fps:g} fps" + (" with calibration" if calibration else "")
    )
    return 0
