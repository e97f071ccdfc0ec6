"""`taiso depth`: a depth camera in the community centre (docs/depth.md).

`record` writes a depth stream in the `taiso-depth` format; `watch` counts the people who come to
the play area and tells the server who lingers (the big screen invites them, the dashboard counts
visitors per day; no image leaves this machine); `play` makes the person in front of the camera a
player of a session, like a phone. Each reads a RealSense camera, a recording (`--recording`) or a
generated scene (`--simulated`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from server.estimation.depth.synthetic import MOTIONS

VISIT = "visit"
SCENES = (VISIT, *MOTIONS)
MISSED_READS = 3  # a camera that gives no frame this many times in a row has stopped


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("depth", help="a depth camera: record it, count visitors, or play with it",
                              description="Use a depth camera (Intel RealSense) in the centre. "
                                          "Without --recording or --simulated the first connected camera is used.")
    sub = p.add_subparsers(dest="depth_command", required=True, metavar="ACTION")

    rec = sub.add_parser("record", help="record a depth stream (taiso-depth folder of 16-bit PNGs)",
                         description="Record depth frames into a new folder in the taiso-depth format "
                                     "(docs/depth.md). Stops after --seconds or --frames, or on Ctrl-C; "
                                     "a cut-off recording keeps every frame written.",
                         epilog="examples:\n  taiso depth record hall-monday --seconds 30\n"
                                "  taiso depth record test-visit --simulated visit",
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    rec.add_argument("out", type=Path, help="the recording's folder (must not exist yet)")
    rec.add_argument("--seconds", type=float, default=None, help="stop after this many seconds of frames")
    _source_options(rec)
    rec.set_defaults(func=run_record)


def _source_options(p: argparse.ArgumentParser) -> None:
    src = p.add_argument_group("depth source (default: the connected RealSense camera)")
    which = src.add_mutually_exclusive_group()
    which.add_argument("--recording", type=Path, metavar="DIR", help="play a taiso-depth recording instead")
    which.add_argument("--simulated", choices=SCENES, metavar="SCENE",
                       help=f"a generated scene instead: {VISIT} (someone walks in, lingers, leaves) or a "
                            f"person exercising ({', '.join(MOTIONS)})")
    src.add_argument("--frames", type=int, default=None, help="stop after this many frames")
    src.add_argument("--serial", default=None, help="the RealSense camera's serial number (several cameras)")
    src.add_argument("--size", default="640x480", metavar="WxH", help="camera resolution (default: %(default)s)")
    src.add_argument("--fps", type=int, default=30, help="camera frame rate (default: %(default)s)")
    src.add_argument("--seed", type=int, default=0, help="seed of a --simulated scene")


def open_source(args: argparse.Namespace):  # noqa: ANN201 - a DepthSource
    """The source the options name; DepthCameraError / DepthRecordingError say what is wrong."""
    from server.estimation.depth import sources  # noqa: PLC0415 - numpy, OpenCV, numba: loaded on use

    if args.recording is not None:
        return sources.RecordedDepth(args.recording)
    if args.simulated is not None:
        return simulated_source(args.simulated, args.seed, args.frames)
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise sources.DepthCameraError(f"--size must look like 640x480, not {args.size!r}") from None
    return sources.RealSenseDepth(width, height, args.fps, args.serial)


def simulated_source(scene: str, seed: int = 0, frames: int | None = None):  # noqa: ANN201 - SimulatedDepth
    """A generated scene as a depth source: the visit, or a person doing one of the exercises
    (a T-pose first, as the depth skeleton's calibration asks)."""
    from server.estimation.depth.sources import SimulatedDepth  # noqa: PLC0415
    from server.estimation.depth.synthetic import DepthScene  # noqa: PLC0415
    from server.estimation.people.visit import VisitScene  # noqa: PLC0415

    if scene == VISIT:
        visit = VisitScene(seed=seed)
        images = visit.render()
        return SimulatedDepth(visit.intrinsics, lambda _i: next(images), visit.fps,
                              min(frames or visit.frames, visit.frames))
    exercise = DepthScene(motion=scene, frames=frames or 300, seed=seed)
    rendered = exercise.render()
    return SimulatedDepth(exercise.intrinsics, lambda _i: next(rendered)[0].depth_mm, exercise.fps, exercise.frames)


def frames_of(source, limit: int | None, live: bool):  # noqa: ANN001, ANN201
    """The source's frames up to `limit`; a camera that stops answering ends with DepthCameraError."""
    from server.estimation.depth.sources import DepthCameraError  # noqa: PLC0415

    count = missed = 0
    while limit is None or count < limit:
        frame = source.read(timeout=1.0)
        if frame is None:
            if not live:
                return
            missed += 1
            if missed >= MISSED_READS:
                raise DepthCameraError(f"the depth camera stopped sending frames ({MISSED_READS} s without one)")
            continue
        missed = 0
        count += 1
        yield frame


def is_live(args: argparse.Namespace) -> bool:
    return args.recording is None and args.simulated is None


def run_record(args: argparse.Namespace) -> int:
    from server.estimation.depth.recording import DepthRecorder, DepthRecordingError  # noqa: PLC0415
    from server.estimation.depth.sources import DepthCameraError  # noqa: PLC0415

    if args.out.exists():
        print(f"taiso depth record: {args.out} exists already; give a new folder", file=sys.stderr)
        return 2
    try:
        source = open_source(args)
    except (DepthCameraError, DepthRecordingError) as exc:
        print(f"taiso depth record: {exc}", file=sys.stderr)
        return 1
    fps = float(getattr(source, "fps", args.fps))
    limit = args.frames
    if args.seconds is not None:
        limit = min(limit or 10**9, max(1, int(round(args.seconds * fps))))
    meta = {"tool": "taiso depth record", "source": ("recording" if args.recording else
                                                     f"simulated:{args.simulated}" if args.simulated else "realsense")}
    written, status = 0, 0
    recorder = DepthRecorder(args.out, source.intrinsics, fps, meta)
    try:
        for frame in frames_of(source, limit, is_live(args)):
            recorder.write(frame)
            written += 1
    except KeyboardInterrupt:
        pass
    except (DepthCameraError, ValueError, OSError) as exc:
        print(f"taiso depth record: {exc}", file=sys.stderr)
        status = 1
    finally:
        recorder.close()
        source.close()
    print(f"{written} frames written to {args.out}")
    return status

