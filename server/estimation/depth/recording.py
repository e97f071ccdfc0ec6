"""Recorded depth streams (`taiso-depth`, version 1): a folder that any tool can read.

    NAME/header.json    {"format": "taiso-depth", "version": 1, "width": 320, "height": 240,
                         "intrinsics": {"fx": .., "fy": .., "cx": .., "cy": ..}, "fps": 30, "meta": {}}
    NAME/frames.jsonl   one line per frame: {"t": seconds, "frame": index, "file": "000000.png"}
    NAME/000000.png     the depth image: 16-bit greyscale PNG, millimetres, 0 = no measurement

PNG is lossless and compresses depth well; frames are written as they come, so a recording that
was cut off keeps every frame listed before the cut. Format reference: docs/depth.md.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from server.estimation.depth.frames import DepthFrame, DepthIntrinsics

FORMAT = "taiso-depth"
VERSION = 1


class DepthRecordingError(ValueError):
    """A recording that cannot be read at all."""


class DepthRecorder:
    """Writes frames to a new recording folder as they come."""

    def __init__(self, path: Path | str, intrinsics: DepthIntrinsics, fps: float, meta: dict | None = None):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=False)
        self.intrinsics = intrinsics
        k = intrinsics
        header = {
            "format": FORMAT,
            "version": VERSION,
            "width": k.width,
            "height": k.height,
            "intrinsics": {"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
            "fps": fps,
            "meta": meta or {},
        }
        (self.path / "header.json").write_text(json.dumps(header, indent=1), encoding="utf-8")
        self._index = open(self.path / "frames.jsonl", "w", encoding="utf-8")  # noqa: SIM115 - closed in close()
        self._count = 0

    def write(self, frame: DepthFrame) -> None:
        if frame.depth_mm.shape != (self.intrinsics.height, self.intrinsics.width):
            raise ValueError(
                f"frame of size {frame.depth_mm.shape[::-1]}, recording is "
                f"{self.intrinsics.width}x{self.intrinsics.height}"
            )
        name = f"{self._count:06d}.png"
        if not cv2.imwrite(str(self.path / name), frame.depth_mm.astype(np.uint16)):
            raise OSError(f"cannot write {self.path / name}")
        self._index.write(json.dumps({"t": frame.t, "frame": frame.index, "file": name}) + "\n")
        self._index.flush()
        self._count += 1

    def close(self) -> None:
        self._index.close()

    def __enter__(self) -> DepthRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_header(path: Path | str) -> tuple[DepthIntrinsics, float, dict]:
    try:
        header = json.loads((Path(path) / "header.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DepthRecordingError(f"{path}: no readable header.json ({exc})") from exc
    if header.get("format") != FORMAT or header.get("version") != VERSION:
        raise DepthRecordingError(f"{path}: not a {FORMAT} version {VERSION} recording")
    try:
        k = header["intrinsics"]
        intrinsics = DepthIntrinsics(
            int(header["width"]), int(header["height"]), float(k["fx"]), float(k["fy"]), float(k["cx"]), float(k["cy"])
        )
        return intrinsics, float(header["fps"]), dict(header.get("meta", {}))
    except (KeyError, TypeError, ValueError) as exc:
        raise DepthRecordingError(f"{path}: header field missing or wrong: {exc}") from exc


def read_frames(path: Path | str) -> Iterator[DepthFrame]:
    """The frames in order. An unreadable image gives an all-zero frame (status `no_depth`)
    rather than ending the stream; a damaged index line ends it."""
    path = Path(path)
    intrinsics, _, _ = read_header(path)
    with open(path / "frames.jsonl", encoding="utf-8") as index:
        for line in index:
            try:
                entry = json.loads(line)
                t, number, name = float(entry["t"]), int(entry["frame"]), str(entry["file"])
            except (ValueError, KeyError, TypeError):
                return
            image = cv2.imread(str(path / Path(name).name), cv2.IMREAD_ANYDEPTH)
            if image is None or image.dtype != np.uint16:
                image = np.zeros((intrinsics.height, intrinsics.width), np.uint16)
            yield DepthFrame(image, intrinsics, t, number)
