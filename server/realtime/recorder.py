"""`taiso serve --record DIR`: write what phones send as recorded keypoint streams.

Off by default. Only participants with recorded consent are written; camera pictures are never
stored (a frame is recorded as the keypoints detected in it). See docs/server.md, "Recording".
"""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import TextIO

from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    StreamHeader,
    frame_to_json,
)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", text)[:40]


class StreamRecorder:
    """One stream file per (session, player, camera) connection, flushed line by line."""

    def __init__(self, directory: Path, session_id: int, slot: int, camera: CameraInfo, fps: float = 30.0) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
        self.path = directory / (
            f"session{session_id}-player{slot}-{_safe(camera.id)}-{stamp}-{time.monotonic_ns() % 10**6:06d}.jsonl"
        )
        self._fh: TextIO = open(self.path, "w", encoding="utf-8")  # noqa: SIM115
        header = StreamHeader(
            format=FORMAT_NAME,
            version=FORMAT_VERSION,
            fps=fps,
            cameras=[camera],
            meta={"recorded_by": "taiso serve --record", "session": session_id, "player": slot},
        )
        self._fh.write(header.model_dump_json(exclude_none=True) + "\n")
        self._fh.flush()

    def write(self, line: FrameLine) -> None:
        self._fh.write(
            frame_to_json(FrameLine.model_validate(line.model_dump(include={"camera", "t", "frame", "people"}))) + "\n"
        )
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()
