"""`taiso detect VIDEO|IMAGES -o STREAM [--preview OUT.mp4]`: camera frames -> keypoint stream.

Reads a video file or a folder of JPEG/PNG images (sorted by name), runs the detector with
tracking across frames, and writes a `taiso-keypoints` stream (docs/stream-format.md) with one
camera. Unusable images are reported and written as frames with no people, so frame numbers stay
aligned with the source.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from server.estimation.detector import MODELS, DetectedPerson, Detector, FrameError
from server.models import ModelsMissing
from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    StreamHeader,
    write_stream,
)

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
    p = subparsers.add_parser("detect", help="2D keypoints from a video or an image folder")
    p.add_argument("source", type=Path, help="video file, or a folder of .jpg/.png images")
    p.add_argument(
        "-o", "--output", type=Path, required=True, help="keypoint stream to write (.jsonl)"
    )
    p.add_argument(
        "--preview", type=Path, metavar="OUT.mp4", help="also write a video with the skeletons"
    )
    p.add_argument("--model", choices=MODELS, default="full", help="landmark model (default: full)")
    p.add_argument("--threads", type=int, default=1, help="onnxruntime threads (default: 1)")
    p.add_argument("--max-people", type=int, default=4, help="people tracked at most (default: 4)")
    p.add_argument(
        "--fps", type=float, default=30.0, help="frame rate of an image folder (default: 30)"
    )
    p.add_argument("--camera", default="cam0", help="camera id in the stream (default: cam0)")
    p.add_argument(
        "--min-confidence",
        type=float,
        default=0.3,
        help="preview: draw joints at least this confident (default: 0.3)",
    )
    p.set_defaults(func=run)


class Source:
    """Frames of a video or an image folder: (index, JPEG bytes or BGR array, or a FrameError)."""

    def __init__(self, path: Path, fps: float):
        self.path = path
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

    def frames(self) -> Iterator[np.ndarray | bytes]:
        if self.images is not None:
            for p in self.images:
                # JPEGs go in as bytes: the same validated path as a phone's frames.
                yield p.read_bytes() if p.suffix.lower() != ".png" else cv2.imread(str(p))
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
    out = image.copy()
    thick = max(2, round(max(image.shape[:2]) / 400))
    for person in people:
        colour = COLOURS[person.id % len(COLOURS)]
        kp = person.keypoints
        ok = kp[:, 2] >= min_conf
        for a, b in SKELETON:
            if ok[a] and ok[b]:
                cv2.line(
                    out,
                    tuple(map(int, kp[a, :2])),
                    tuple(map(int, kp[b, :2])),
                    colour,
                    thick,
                    cv2.LINE_AA,
                )
        for x, y, _ in kp[ok]:
            cv2.circle(out, (int(x), int(y)), thick + 2, colour, -1, cv2.LINE_AA)
    return out


def run(args: argparse.Namespace) -> int:
    source = Source(args.source, args.fps)
    try:
        detector = Detector(model=args.model, threads=args.threads, max_people=args.max_people)
    except (ModelsMissing, ValueError) as exc:
        print(f"taiso detect: {exc}", file=sys.stderr)
        return 1
    writer = None
    if args.preview:
        fourcc = cv2.VideoWriter_fourcc(*"mp4v")
        writer = cv2.VideoWriter(
            str(args.preview), fourcc, source.fps, (source.width, source.height)
        )
        if not writer.isOpened():
            print(f"taiso detect: cannot write {args.preview}", file=sys.stderr)
            return 1
    frames: list[FrameLine] = []
    bad = 0
    started = shown = time.perf_counter()
    for i, frame in enumerate(source.frames()):
        try:
            people = detector.detect(frame)
        except FrameError as exc:
            bad += 1
            name = source.images[i].name if source.images else f"frame {i}"
            sys.stderr.write(f"\n{name}: {exc} [{exc.code}]\n")
            people = []
        frames.append(
            FrameLine(
                camera=args.camera,
                t=i / source.fps,
                frame=i,
                people=[p.to_protocol() for p in people],
            )
        )
        if writer is not None:
            image = (
                frame
                if isinstance(frame, np.ndarray)
                else cv2.imdecode(np.frombuffer(frame, np.uint8), 1)
            )
            if image is not None and image.shape[:2] == (source.height, source.width):
                writer.write(draw(image, people, args.min_confidence))
        if time.perf_counter() - shown > 0.25 or i + 1 == source.count:
            progress(i + 1, source.count, started)
            shown = time.perf_counter()
    sys.stderr.write("\n")
    if writer is not None:
        writer.release()
    header = StreamHeader(
        format=FORMAT_NAME,
        version=FORMAT_VERSION,
        fps=source.fps,
        cameras=[CameraInfo(id=args.camera, width=source.width, height=source.height)],
        meta={
            "tool": "taiso detect",
            "source": source.path.name,
            "model": f"blazepose-{args.model}",
            "detector_runs": detector.detector_runs,
            "unusable_frames": bad,
        },
    )
    write_stream(args.output, header, frames)
    people = sum(len(f.people) for f in frames)
    print(
        f"{len(frames)} frames, {people} person detections, {bad} unusable frames -> {args.output}"
    )
    return 0
