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
import time
from pathlib import Path

VISIT = "visit"
# estimation/depth/synthetic.py's MOTIONS (a test holds them equal; importing it would load numpy for --help)
MOTIONS = ("raise_sideways", "raise_forward", "elbow_bend", "wave", "swing")
SCENES = (VISIT, *MOTIONS)
EMPTY_FRAMES = 10  # an exercise scene's empty room first: estimation/depth/foreground.py learns from 10
MISSED_READS = 3  # a camera that gives no frame this many times in a row has stopped


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "depth",
        help="a depth camera: record it, count visitors, or play with it",
        description="Use a depth camera (Intel RealSense) in the centre. "
        "Without --recording or --simulated the first connected camera is used.",
    )
    sub = p.add_subparsers(dest="depth_command", required=True, metavar="ACTION")

    rec = sub.add_parser(
        "record",
        help="record a depth stream (taiso-depth folder of 16-bit PNGs)",
        description="Record depth frames into a new folder in the taiso-depth format "
        "(docs/depth.md). Stops after --seconds or --frames, or on Ctrl-C; "
        "a cut-off recording keeps every frame written.",
        epilog="examples:\n  taiso depth record hall-monday --seconds 30\n"
        "  taiso depth record test-visit --simulated visit",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    rec.add_argument("out", type=Path, help="the recording's folder (must not exist yet)")
    rec.add_argument("--seconds", type=float, default=None, help="stop after this many seconds of frames")
    _source_options(rec)
    rec.set_defaults(func=run_record)

    watch = sub.add_parser(
        "watch",
        help="count visitors and tell the big screen who lingers",
        description="Track the people in front of the depth camera and report to the "
        "server only counts and events (someone arrived, became "
        "'interested' by staying, left): the dashboard counts visitors per "
        "day and an idle big screen invites whoever lingers to join. No "
        "image leaves this machine. Start it with the area empty (its first "
        "frames are the background). An admin issues the --token on the "
        "dashboard's Visitors page.",
        epilog="examples:\n  taiso depth watch --server https://192.168.1.20:8000 --token TOKEN\n"
        "  taiso depth watch --server http://127.0.0.1:8000 --token TOKEN --simulated visit",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _server_options(watch)
    watch.add_argument("--token", required=True, help="the watcher's token (dashboard: Visitors, Add a depth camera)")
    watch.add_argument(
        "--camera-height",
        type=float,
        default=1.25,
        metavar="M",
        help="the camera's height above the floor in metres (default: %(default)s)",
    )
    watch.add_argument(
        "--linger",
        type=float,
        default=4.0,
        metavar="S",
        help="seconds in view before a person counts as interested (default: %(default)s)",
    )
    watch.add_argument(
        "--realtime",
        action="store_true",
        help="play a --recording or --simulated scene at its own frame rate (default: as fast as it is processed)",
    )
    _source_options(watch)
    watch.set_defaults(func=run_watch)

    play = sub.add_parser(
        "play",
        help="the person in front of the depth camera plays, like a phone",
        description="Join a session's player slot with its join code, as a phone would, and "
        "send the person's skeleton from the depth camera: COCO-17 keypoints in "
        "the camera's image with the metric joints as world landmarks. The "
        "camera first sees the play area empty (its first frames are the background); "
        "then the person steps in and holds a T-pose (arms out) for a moment so "
        "the skeleton learns their size.",
        epilog="example:\n  taiso depth play --server https://192.168.1.20:8000 --code 123456",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _server_options(play)
    play.add_argument("--code", required=True, help="the player's join code (the lobby shows it)")
    _source_options(play)
    play.set_defaults(func=run_play)


def _server_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--server", required=True, help="the server's address, e.g. https://192.168.1.20:8000")
    p.add_argument(
        "--ca",
        type=Path,
        default=None,
        metavar="FILE",
        help="the centre's CA certificate for https (default: ./taiso-tls/centre-ca.pem if there)",
    )


def _verify(args: argparse.Namespace) -> bool | str:
    ca = args.ca or (Path("taiso-tls") / "centre-ca.pem")
    return str(ca) if args.server.startswith("https://") and ca.is_file() else True


def _source_options(p: argparse.ArgumentParser) -> None:
    src = p.add_argument_group("depth source (default: the connected RealSense camera)")
    which = src.add_mutually_exclusive_group()
    which.add_argument("--recording", type=Path, metavar="DIR", help="play a taiso-depth recording instead")
    which.add_argument(
        "--simulated",
        choices=SCENES,
        metavar="SCENE",
        help=f"a generated scene instead: {VISIT} (someone walks in, lingers, leaves) or a "
        f"person exercising ({', '.join(MOTIONS)})",
    )
    src.add_argument("--frames", type=int, default=None, help="stop after this many frames")
    src.add_argument("--serial", default=None, help="the RealSense camera's serial number (several cameras)")
    src.add_argument("--size", default="640x480", metavar="WxH", help="camera resolution (default: %(default)s)")
    src.add_argument("--fps", type=int, default=30, help="camera frame rate (default: %(default)s)")
    src.add_argument("--seed", type=int, default=0, help="seed of a --simulated scene")


def open_source(args: argparse.Namespace):  # -> a DepthSource
    """The source the options name; DepthCameraError / DepthRecordingError say what is wrong."""
    from server.estimation.depth import sources  # numpy, OpenCV, numba: loaded on use

    if args.recording is not None:
        return sources.RecordedDepth(args.recording)
    if args.simulated is not None:
        return simulated_source(args.simulated, args.seed, args.frames)
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise sources.DepthCameraError(f"--size must look like 640x480, not {args.size!r}") from None
    return sources.RealSenseDepth(width, height, args.fps, args.serial)


def simulated_source(scene: str, seed: int = 0, frames: int | None = None, fps: float = 30.0):
    """A generated scene as a depth source: the visit, or a person doing one of the exercises after
    EMPTY_FRAMES of the empty room (the background a camera sees before they step in) and a T-pose
    (the depth skeleton's calibration). `fps` is the exercise scene's camera rate."""
    import numpy as np

    from server.estimation.depth.render import render_depth
    from server.estimation.depth.sources import SimulatedDepth
    from server.estimation.depth.synthetic import DepthScene
    from server.estimation.people.visit import VisitScene

    if scene == VISIT:
        visit = VisitScene(seed=seed)
        images = visit.render()
        return SimulatedDepth(
            visit.intrinsics, lambda _i: next(images), visit.fps, min(frames or visit.frames, visit.frames)
        )
    total = frames or int(10 * fps)
    exercise = DepthScene(
        motion=scene,
        frames=max(1, total - EMPTY_FRAMES),
        fps=fps,
        seed=seed,
        tpose_frames=max(8, round(0.5 * fps)),
        transition_frames=max(4, round(0.6 * fps)),
    )
    rendered = exercise.render()
    rng = np.random.default_rng(seed + 99)

    def draw(i: int) -> np.ndarray:
        if i < EMPTY_FRAMES:
            return render_depth(exercise.intrinsics, [], exercise.room, exercise.faults, rng)[0]
        return next(rendered)[0].depth_mm

    return SimulatedDepth(exercise.intrinsics, draw, fps, total)


def frames_of(source, limit: int | None, live: bool):
    """The source's frames up to `limit`; a camera that stops answering ends with DepthCameraError."""
    from server.estimation.depth.sources import DepthCameraError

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
    from server.estimation.depth.recording import DepthRecorder, DepthRecordingError
    from server.estimation.depth.sources import DepthCameraError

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
    meta = {
        "tool": "taiso depth record",
        "source": ("recording" if args.recording else f"simulated:{args.simulated}" if args.simulated else "realsense"),
    }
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


def paced(frames, fps: float, on: bool):
    """The frames, at `fps` when `on` (a recording or scene played as a camera would give it)."""
    start = time.monotonic()
    for n, frame in enumerate(frames):
        if on:
            time.sleep(max(0.0, start + n / fps - time.monotonic()))
        yield frame


def run_watch(args: argparse.Namespace) -> int:
    from server.estimation.depth.recording import DepthRecordingError
    from server.estimation.depth.sources import DepthCameraError
    from server.estimation.people.detection import Region
    from server.realtime.depth_watcher import Reporter, VisitWatch, WatchRefused

    if not args.server.startswith(("http://", "https://")):
        print(f"taiso depth watch: --server must start with http:// or https://, not {args.server!r}", file=sys.stderr)
        return 2
    try:
        source = open_source(args)
    except (DepthCameraError, DepthRecordingError) as exc:
        print(f"taiso depth watch: {exc}", file=sys.stderr)
        return 1
    fps = float(getattr(source, "fps", args.fps))
    watch = VisitWatch(Region(floor_y_m=args.camera_height), seed=args.seed, fps=fps, linger_s=args.linger)
    reporter = Reporter(args.server, args.token, _verify(args))
    status, warned = 0, None
    try:
        for frame in paced(frames_of(source, args.frames, is_live(args)), fps, args.realtime and not is_live(args)):
            events = watch.push(frame)
            for e in events:
                print(f"person {e['person']} {e['event']}", flush=True)
            reporter.send(events, watch.in_view, watch.interested)
            if reporter.unreachable != warned:
                warned = reporter.unreachable
                if warned:
                    print(f"taiso depth watch: the server does not answer ({warned}); trying again", file=sys.stderr)
        # the end of a recording or scene: everyone has left
        watch.in_view = watch.interested = 0
        reporter.send([], 0, 0, force=True)
    except KeyboardInterrupt:
        pass
    except WatchRefused as exc:
        print(f"taiso depth watch: the server refused the report: {exc}", file=sys.stderr)
        status = 1
    except DepthCameraError as exc:
        print(f"taiso depth watch: {exc}", file=sys.stderr)
        status = 1
    finally:
        source.close()
        reporter.close()
    print(f"visitors counted: {reporter.counted['visitors']}, interested: {reporter.counted['interested']}")
    return status


def run_play(args: argparse.Namespace) -> int:
    import asyncio
    import os

    from server.commands.display import socket_url
    from server.estimation.depth.recording import DepthRecordingError
    from server.estimation.depth.sources import DepthCameraError
    from server.realtime.depth_player import play
    from server.realtime.phone_client import ReplayError

    try:
        source = open_source(args)
    except (DepthCameraError, DepthRecordingError) as exc:
        print(f"taiso depth play: {exc}", file=sys.stderr)
        return 1
    url = socket_url(args.server) + "/ws/capture"
    verify = _verify(args)
    if isinstance(verify, str):  # the centre's CA: the websockets client's default context reads it from here
        os.environ["SSL_CERT_FILE"] = verify
    try:
        report = asyncio.run(play(frames_of(source, args.frames, is_live(args)), source.intrinsics, url, args.code))
    except KeyboardInterrupt:
        return 0
    except (ReplayError, DepthCameraError, OSError) as exc:
        print(f"taiso depth play: {exc}", file=sys.stderr)
        return 1
    finally:
        source.close()
    seen = ", ".join(f"{k} {v}" for k, v in sorted(report.statuses.items()))
    print(f"{report.frames} frames sent ({seen}); the server acknowledged {report.replay.acked}")
    return 0
