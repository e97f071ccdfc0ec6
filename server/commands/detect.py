"""`taiso detect VIDEO|IMAGES [...] -o STREAM [--calibration FILE] [--preview OUT.mp4]`.

Reads video files or folders of JPEG/PNG images (sorted by name), one per camera, runs one
detector (with tracking across frames) per camera and writes one `taiso-keypoints` stream
(docs/stream-format.md) with all of them, frame lines interleaved by frame number. Camera ids are
the `--camera` names, else the file or folder names; with `--calibration` they are matched to the
file's cameras by name (`cam01.mp4` = `cam_01`), the header carries each camera's K and the
keypoints are undistorted, so that `taiso estimate STREAM --calibration FILE` is the next step.
With three or more calibrated cameras, a person whose left and right labels the other cameras'
epipolar geometry contradicts (the pose model swapped them in that view) has them exchanged
(server/estimation/multiview/sides.py; `--keep-sides` turns this off).

Frame i's lines (one per camera) are written (and flushed) as soon as they are done: Ctrl-C stops with what was
written, a valid stream. `-o` is checked before any work. Coordinates are rounded to what the
model resolves (0.1 px, confidence to 3 digits, `world` to 1 mm). Unusable images are reported and
written as frames with no people, so frame numbers stay aligned with the source.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from server.models import LANDMARK_FILES

if TYPE_CHECKING:  # OpenCV, numpy and onnxruntime load when a detection runs, not for --help
    import numpy as np

    from server.estimation.detection.frames import FrameError
    from server.estimation.detector import DetectedPerson, Detector
    from server.estimation.importers.calibration_toml import CalibratedCamera
    from server.estimation.multiview.sides import SideRepair
    from server.protocol.stream import PersonKeypoints, StreamHeader

MODELS = tuple(LANDMARK_FILES)
IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png"}
# COCO-17 limbs drawn in the preview.
SKELETON = (
    (5, 7),
    (7, 9),
    (6, 8),
    (8, 10),
    (5, 6),
    (5, 11),
    (6, 12),
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
)
COLOURS = ((0, 200, 255), (255, 120, 0), (0, 220, 0), (200, 0, 255), (0, 0, 255), (255, 255, 0))


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "detect", help="2D keypoints from videos or image folders (one per camera)",
        description="Detect people's 2D keypoints in one or more videos or image folders (one per camera) "
                    "and write one keypoint stream. Frame lines are written as they are done; Ctrl-C keeps "
                    "them. With --calibration, the cameras are matched to the file's by name, a person's "
                    "left/right labels are repaired where three or more calibrated cameras show them swapped, "
                    "and the next step is `taiso estimate STREAM --calibration FILE`.",
        epilog="example (four cameras of one recording):\n"
               "  taiso detect videos/cam01.mp4 videos/cam02.mp4 videos/cam03.mp4 videos/cam04.mp4 \\\n"
               "      --calibration calibration/Calib.toml -o recording.jsonl\n"
               "  taiso estimate recording.jsonl --calibration calibration/Calib.toml -o angles.jsonl",
        formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "sources",
        nargs="+",
        type=Path,
        metavar="SOURCE",
        help="video file, or a folder of .jpg/.png images; one per camera",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="keypoint stream to write (.jsonl)")
    p.add_argument(
        "--camera",
        action="append",
        metavar="NAME",
        help="camera id, once per SOURCE in order, or NAME,NAME,... (default: the file names)",
    )
    p.add_argument(
        "--calibration",
        type=Path,
        metavar="FILE",
        help="anipose/Pose2Sim TOML: the cameras' K in the header and undistorted keypoints",
    )
    p.add_argument(
        "--preview",
        type=Path,
        metavar="OUT.mp4",
        help="also write a video with the skeletons (OUT_<camera>.mp4 with several cameras)",
    )
    p.add_argument("--keep-sides", action="store_true",
                   help="with --calibration: keep each camera's own left/right labels (by default a person's "
                        "labels are exchanged where three or more calibrated cameras show them swapped)")  # fmt: skip
    p.add_argument("--model", choices=MODELS, default="full", help="landmark model (default: full)")
    p.add_argument("--threads", type=int, default=1, help="onnxruntime threads (default: 1)")
    p.add_argument("--max-people", type=int, default=4, help="people tracked at most per camera (default: 4)")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of an image folder (default: 30)")
    p.add_argument("--min-confidence", type=float, default=0.3,
                   help="preview: draw joints at least this confident (default: 0.3)")  # fmt: skip
    p.set_defaults(func=run)


class Source:
    """Frames of a video or an image folder: (index, JPEG bytes or BGR array, or a FrameError)."""

    def __init__(self, path: Path, fps: float):
        import cv2

        self.path = path
        self.images: list[Path] | None
        if path.is_dir():
            self.images = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            if not self.images:
                raise SystemExit(f"taiso detect: no .jpg or .png images in {path}")
            self.fps, self.count = fps, len(self.images)
            first = cv2.imread(str(self.images[0]))
            if first is None:
                raise SystemExit(f"taiso detect: cannot read {self.images[0]}")
            self.height, self.width = first.shape[:2]
        elif path.is_file():
            self.images = None
            cap = cv2.VideoCapture(str(path))
            if not cap.isOpened():
                raise SystemExit(f"taiso detect: {path} is not a readable video")
            self.fps = cap.get(cv2.CAP_PROP_FPS) or fps
            self.count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            self.width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
            self.height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
            cap.release()
        else:
            raise SystemExit(f"taiso detect: {path} does not exist")

    @property
    def name(self) -> str:
        """The default camera id: the file name without its suffix, or the folder's name."""
        return (self.path.name if self.images is not None else self.path.stem)[:64] or "cam"

    def frames(self) -> Iterator[np.ndarray | bytes | FrameError]:
        import cv2

        from server.estimation.detection.frames import FrameError

        if self.images is not None:
            for p in self.images:
                # JPEGs go in as bytes: the same validated path as a phone's frames.
                if p.suffix.lower() != ".png":
                    yield p.read_bytes()
                elif (image := cv2.imread(str(p))) is not None:
                    yield image
                else:
                    yield FrameError("frame.corrupt_png", "the PNG could not be decoded")
            return
        cap = cv2.VideoCapture(str(self.path))
        try:
            while True:
                ok, frame = cap.read()
                if not ok:
                    return
                yield frame
        finally:
            cap.release()


def progress(done: int, total: int, started: float) -> None:
    """One-line progress bar on stderr."""
    width = 30
    frac = min(done / total, 1.0) if total else 0.0
    rate = done / max(time.perf_counter() - started, 1e-9)
    bar = "#" * int(frac * width)
    sys.stderr.write(f"\r[{bar:<{width}}] {done}/{total or '?'} frames, {rate:.1f} frames/s")
    sys.stderr.flush()


def draw(image: np.ndarray, people: list[DetectedPerson], min_conf: float) -> np.ndarray:
    import cv2

    out = image.copy()
    thick = max(2, round(max(image.shape[:2]) / 400))
    for person in people:
        assert person.id is not None, "the detector returns confirmed tracks only"
        colour = COLOURS[person.id % len(COLOURS)]
        kp = person.keypoints
        ok = kp[:, 2] >= min_conf
        for a, b in SKELETON:
            if ok[a] and ok[b]:
                cv2.line(out, tuple(map(int, kp[a, :2])), tuple(map(int, kp[b, :2])), colour, thick, cv2.LINE_AA)
        for x, y, _ in kp[ok]:
            cv2.circle(out, (int(x), int(y)), thick + 2, colour, -1, cv2.LINE_AA)
    return out


def _round(value: float | None, digits: int) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value, digits)


def rounded(person: PersonKeypoints) -> PersonKeypoints:
    """The person with coordinates to 0.1 px, confidences to 3 digits and `world` to 1 mm: what
    the model resolves (its landmarks come from a 256 px crop), a third of the bytes per line."""
    keypoints = [[_round(x, 1), _round(y, 1), _round(c, 3)] for x, y, c in person.keypoints]
    world = None if person.world is None else [[_round(v, 3) for v in p] for p in person.world]
    return person.model_copy(update={"keypoints": keypoints, "world": world})


def output_problem(path: Path, sources: list[Path]) -> str | None:
    """Why the stream cannot be written to `path`, checked before any work; None when it can."""
    if path.is_dir():
        return f"{path} is a folder; give a file name such as {path / 'stream.jsonl'}"
    folder = path.parent
    if not folder.is_dir():
        return f"cannot write {path}: the folder {folder} does not exist"
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        return f"cannot write {path}: permission denied"
    if any(path.resolve() == s.resolve() for s in sources):
        return f"the output {path} would overwrite an input"
    return None


def camera_ids(args: argparse.Namespace, sources: list[Source]) -> list[str]:
    """--camera names (repeated, or comma-separated), else the sources' names made unique."""
    if args.camera:
        names = [n.strip() for arg in args.camera for n in arg.split(",")]
        if len(names) != len(sources) or not all(names) or len(set(names)) != len(names):
            raise SystemExit(f"taiso detect: give one distinct --camera name per source ({len(sources)}), "
                             f"got {', '.join(names)}")  # fmt: skip
        if any(len(n) > 64 for n in names):
            raise SystemExit("taiso detect: a camera name is at most 64 characters")
        return names
    ids: list[str] = []
    for s in sources:
        ids.append(s.name if s.name not in ids else f"{s.name}_{len(ids)}")
    return ids


def calibrations(path: Path, ids: list[str], sources: list[Source]) -> dict[str, CalibratedCamera]:
    """The calibrated camera of each id that fits its video; warnings for what does not."""
    from server.estimation.importers.calibration_toml import CalibrationFileError, match_by_name, read_calibration

    try:
        calibrated = read_calibration(path)
    except CalibrationFileError as exc:
        raise SystemExit(f"taiso detect: {path}: {exc}") from None
    named = match_by_name(ids, calibrated)
    if named is None:
        raise SystemExit(f"taiso detect: the cameras ({', '.join(ids)}) do not match the cameras of {path} "
                         f"({', '.join(c.name for c in calibrated)}) by name; name them with --camera")  # fmt: skip
    fitting = {}
    for cid, source in zip(ids, sources, strict=True):
        cam = named[cid].camera
        if (source.width, source.height) != (cam.width, cam.height):
            print(f"warning: {source.path.name} is {source.width}x{source.height} but the calibration's "
                  f"{named[cid].name} is {cam.width}x{cam.height} (rotated or resized?): camera {cid} is written "
                  "without its calibration", file=sys.stderr)  # fmt: skip
            continue
        fitting[cid] = named[cid]
    return fitting


def _undistorted(person: PersonKeypoints, cal: CalibratedCamera) -> PersonKeypoints:
    import numpy as np

    xy = np.array([[np.nan if v is None else v for v in kp[:2]] for kp in person.keypoints], dtype=float)
    und = cal.undistort(xy)
    keypoints = [kp if kp[0] is None else [float(u), float(v), kp[2]]
                 for kp, (u, v) in zip(person.keypoints, und, strict=True)]  # fmt: skip
    return person.model_copy(update={"keypoints": keypoints})


def preview_path(preview: Path, camera: str, several: bool) -> Path:
    return preview.with_name(f"{preview.stem}_{camera}{preview.suffix}") if several else preview


def run(args: argparse.Namespace) -> int:
    problem = output_problem(args.output, args.sources)
    if problem:
        print(f"taiso detect: {problem}", file=sys.stderr)
        return 2
    try:
        return _detect(args)
    except KeyboardInterrupt:  # before the first frame: nothing was written
        print("\ntaiso detect: interrupted", file=sys.stderr)
        return 130


def _detect(args: argparse.Namespace) -> int:
    """The command's stages: open the sources, detectors and previews; the stream's header;
    every frame of every camera in turn; the summary."""
    sources = [Source(path, args.fps) for path in args.sources]
    ids = camera_ids(args, sources)
    calibrated = calibrations(args.calibration, ids, sources) if args.calibration else {}
    if len({round(s.fps, 3) for s in sources}) > 1:
        print(
            "warning: the sources' frame rates differ ("
            + ", ".join(f"{s.fps:g}" for s in sources)
            + f"); each camera's times use its own, the header says {sources[0].fps:g}",
            file=sys.stderr,
        )
    (detectors, writers), problem = _opened(args, ids, sources)
    if problem is not None:
        print(f"taiso detect: {problem}", file=sys.stderr)
        return 1
    cams = Cameras(sources, ids, calibrated, detectors, writers, _side_repair(args, calibrated))
    header = _header(args, ids, sources, calibrated)
    if cams.sides is not None:
        header.meta["left_right"] = "repaired across the calibrated cameras (multiview.sides)"
    try:
        out = open(args.output, "w", encoding="utf-8")  # noqa: SIM115 - closed in the finally below
    except OSError as exc:
        print(f"taiso detect: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    try:
        tally, interrupted = _written(args, cams, header, out)
    finally:
        out.close()
        for writer in writers:
            writer.release()
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    plural = "s" if len(sources) > 1 else ""
    what = (f"{tally.lines} frame{'s' if tally.lines != 1 else ''} from {len(sources)} camera{plural}, "
            f"{tally.people} person detections, {tally.bad} unusable frames -> {args.output}")  # fmt: skip
    if cams.sides is not None:
        what += f"; left/right labels exchanged in {cams.sides.repaired} person-frames to agree with the other cameras"
    if interrupted:
        print(f"taiso detect: interrupted; kept {what}", file=sys.stderr)
        return 130
    print(what)
    return 0


def _side_repair(args: argparse.Namespace, calibrated: dict[str, CalibratedCamera]) -> SideRepair | None:
    """The cross-camera left/right repair, with three or more calibrated cameras (two that
    disagree cannot say which one is wrong) unless --keep-sides."""
    from server.estimation.multiview.sides import SideRepair

    if args.keep_sides or len(calibrated) < 3:
        return None
    return SideRepair({cid: cal.camera for cid, cal in calibrated.items()})


def _opened(args: argparse.Namespace, ids: list[str],
            sources: list[Source]) -> tuple[tuple[list[Detector], list[Any]], str | None]:  # fmt: skip
    """INPUTS: the options, the camera ids and sources. OUTPUTS: one detector per source and, with
    --preview, one video writer per source; the problem (models missing, a bad option, a preview
    that cannot be written) instead, with nothing opened past it."""
    import cv2

    from server.estimation.detector import Detector
    from server.models import ModelsMissing

    try:
        detectors = [Detector(model=args.model, threads=args.threads, max_people=args.max_people) for _ in sources]
    except (ModelsMissing, ValueError) as exc:
        return ([], []), str(exc)
    writers: list[Any] = []
    if args.preview:
        for cid, source in zip(ids, sources, strict=True):
            path = preview_path(args.preview, cid, len(sources) > 1)
            writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), source.fps,
                                     (source.width, source.height))  # fmt: skip
            if not writer.isOpened():
                return (detectors, writers), f"cannot write {path}"
            writers.append(writer)
    return (detectors, writers), None


def _header(args: argparse.Namespace, ids: list[str], sources: list[Source],
            calibrated: dict[str, CalibratedCamera]) -> StreamHeader:  # fmt: skip
    """INPUTS: the options, the cameras and their calibrations. OUTPUTS: the stream's header (each
    camera's size and, when calibrated, its intrinsics; the calibration's pose in `meta`)."""
    from server.protocol.stream import FORMAT_NAME, FORMAT_VERSION, CameraInfo, Intrinsics, StreamHeader

    cameras = []
    for cid, source in zip(ids, sources, strict=True):
        cal = calibrated.get(cid)
        K = None if cal is None else cal.camera.K
        intrinsics = None if K is None else Intrinsics(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2])
        cameras.append(CameraInfo(id=cid, width=source.width, height=source.height, intrinsics=intrinsics))
    meta: dict = {"tool": "taiso detect", "sources": [s.path.name for s in sources], "model": f"blazepose-{args.model}"}
    if calibrated:
        meta["calibration"] = {cid: {"name": cal.name, "rotation": cal.camera.R.tolist(),
                                     "translation": cal.camera.t.tolist(), "undistorted": True}
                               for cid, cal in calibrated.items()}  # fmt: skip
    return StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=sources[0].fps, cameras=cameras, meta=meta)


@dataclass
class Cameras:
    """The opened cameras, by index: source, id, calibration (if any), detector, preview (if any)."""

    sources: list[Source]
    ids: list[str]
    calibrated: dict[str, CalibratedCamera]
    detectors: list[Detector]
    writers: list[Any]
    sides: SideRepair | None = None  # cross-camera left/right repair (3+ calibrated cameras)


@dataclass
class Tally:
    lines: int = 0
    people: int = 0
    bad: int = 0  # frames the detector could not use


def _written(args: argparse.Namespace, cams: Cameras, header: StreamHeader, out: TextIO) -> tuple[Tally, bool]:
    """INPUTS: the options, the opened cameras, the header and the output file. OUTPUTS: what was
    written (the header, then frame i of every camera in turn until each source ends, with a
    progress bar on a terminal) and whether Ctrl-C stopped it (the lines written are kept)."""
    tally = Tally()
    total = sum(s.count for s in cams.sources)
    started = shown = time.perf_counter()
    tty = sys.stderr.isatty()  # a progress bar on a terminal, not in logs
    try:
        out.write(header.model_dump_json(exclude_none=True) + "\n")
        out.flush()
        iters = [iter(s.frames()) for s in cams.sources]
        active = list(range(len(cams.sources)))
        i = 0
        while active:
            done = []
            for c in list(active):
                frame = next(iters[c], None)
                if frame is None:
                    active.remove(c)
                    continue
                done.append((c, frame, *_detected(cams, c, i, frame, tally)))
            if cams.sides is not None:
                _repair_sides(cams, done)
            for c, frame, found, seen in done:
                _write_line(args, cams, c, i, frame, found, seen, out, tally)
                if tty and (time.perf_counter() - shown > 0.25 or tally.lines == total):
                    progress(tally.lines, total, started)
                    shown = time.perf_counter()
            i += 1
    except KeyboardInterrupt:
        return tally, True
    return tally, False


def _detected(cams: Cameras, c: int, i: int, frame: Any,
              tally: Tally) -> tuple[list[DetectedPerson], list[PersonKeypoints]]:  # fmt: skip
    """Frame i of camera c: its people (none, and a message, for a frame the detector cannot use),
    and the same as stream records, undistorted when calibrated."""
    from server.estimation.detector import FrameError

    source, cid = cams.sources[c], cams.ids[c]
    try:
        if isinstance(frame, FrameError):  # a frame the reader could not decode (a corrupt PNG)
            raise frame
        found = cams.detectors[c].detect(frame)
    except FrameError as exc:
        tally.bad += 1
        name = source.images[i].name if source.images else f"{cid} frame {i}"
        sys.stderr.write(f"\n{name}: {exc} [{exc.code}]\n")
        found = []
    seen = [p.to_protocol() for p in found]
    if cid in cams.calibrated:
        seen = [_undistorted(p, cams.calibrated[cid]) for p in seen]
    return found, seen


def _repair_sides(cams: Cameras, done: list[tuple[int, Any, list[DetectedPerson], list[PersonKeypoints]]]) -> None:
    """Exchange left and right, in place, of the people whose labels the other calibrated
    cameras contradict (multiview.sides)."""
    import numpy as np

    from server.estimation.multiview.sides import COCO_MIRROR

    assert cams.sides is not None
    frame = {cams.ids[c]: [(p.id, np.array(p.keypoints, dtype=float)) for p in seen]
             for c, _, _, seen in done if cams.ids[c] in cams.calibrated}  # fmt: skip
    flips = cams.sides.repair(frame)
    for c, _, _, seen in done:
        for k, flip in enumerate(flips.get(cams.ids[c], [])):
            if flip:
                p = seen[k]
                world = None if p.world is None else [p.world[j] for j in COCO_MIRROR]
                seen[k] = p.model_copy(update={"keypoints": [p.keypoints[j] for j in COCO_MIRROR], "world": world})


def _write_line(args: argparse.Namespace, cams: Cameras, c: int, i: int, frame: Any, found: list[DetectedPerson],
                seen: list[PersonKeypoints], out: TextIO, tally: Tally) -> None:  # fmt: skip
    """Frame i of camera c as one stream line; drawn into the preview if there is one."""
    import cv2
    import numpy as np

    from server.estimation.detector import FrameError
    from server.protocol.stream import FrameLine, frame_to_json

    source, cid = cams.sources[c], cams.ids[c]
    line = FrameLine(camera=cid, t=round(i / source.fps, 6), frame=i, people=[rounded(p) for p in seen])
    out.write(frame_to_json(line) + "\n")
    out.flush()
    tally.lines += 1
    tally.people += len(seen)
    if cams.writers and not isinstance(frame, FrameError):
        image = frame if isinstance(frame, np.ndarray) else cv2.imdecode(np.frombuffer(frame, np.uint8), 1)
        if image is not None and image.shape[:2] == (source.height, source.width):
            cams.writers[c].write(draw(image, found, args.min_confidence))
