"""Recorded keypoint streams (JSON Lines): one header line, then one line per camera frame.

The same `FrameLine` object is what a phone sends over `/ws/capture`, so replaying a file and a live
phone go through one code path. Format reference: docs/stream-format.md.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from pydantic.json_schema import models_json_schema

FORMAT_NAME: Final = "taiso-keypoints"
FORMAT_VERSION = 1
MAX_LINE_BYTES = 1_000_000
MAX_PEOPLE = 32
# Integers a client sends stay below 2**53: displays and phones read JSON numbers as doubles
# (JavaScript, Godot), and a 4,000-digit frame number must not reach them.
MAX_INT = 2**53 - 1


class Intrinsics(BaseModel):
    model_config = ConfigDict(extra="forbid")
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float


class CameraInfo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str = Field(min_length=1, max_length=64)
    width: int = Field(gt=0, le=20000)
    height: int = Field(gt=0, le=20000)
    intrinsics: Intrinsics | None = None


class StreamHeader(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: Literal["taiso-keypoints"]
    version: int
    layout: Literal["coco17"] = "coco17"
    fps: float = Field(gt=0, le=1000)
    cameras: list[CameraInfo] = Field(min_length=1, max_length=16)
    # Free-form provenance (tool, source file, ground-truth notes); never interpreted.
    meta: dict = Field(default_factory=dict)


class PersonKeypoints(BaseModel):
    """One person in one frame. `keypoints` is 17 [x, y, confidence] triples, pixels.

    Values are kept as sent (NaN and short lists included) so that the estimator can mask
    them joint by joint; see `keypoint_problem` for what is wrong with a person.
    """

    model_config = ConfigDict(extra="forbid")
    id: int | None = Field(default=None, ge=0, le=MAX_INT)
    keypoints: list[list[float | None]]  # null = not detected
    # Optional (added in stream version 1, readers ignore it when absent): the pose model's own 3D
    # guess, 17 [x, y, z] triples in metres in COCO-17 order, camera-aligned (x right in the image,
    # y down, z away from the camera), origin at the hip midpoint (BlazePose's world landmarks).
    world: list[list[float | None]] | None = Field(
        default=None, description="the pose model's 3D landmarks: 17 [x, y, z], metres, origin at the hip midpoint"
    )


class FrameLine(BaseModel):
    model_config = ConfigDict(extra="forbid")
    camera: str = Field(min_length=1, max_length=64)
    t: float  # seconds on the sending camera's clock
    frame: int = Field(ge=0, le=MAX_INT)
    people: list[PersonKeypoints] = Field(default_factory=list, max_length=MAX_PEOPLE)


def keypoint_problem(person: PersonKeypoints) -> str | None:
    """Why this person's keypoints cannot be used as a 17x3 array, or None when they can."""
    kps = person.keypoints
    if len(kps) != 17:
        return f"expected 17 keypoints, got {len(kps)}"
    for i, triple in enumerate(kps):
        if len(triple) != 3:
            return f"keypoint {i} has {len(triple)} values, expected [x, y, confidence]"
    return None


def keypoint_array(person: PersonKeypoints) -> np.ndarray:
    """(17, 3) float array, null as NaN; call only when `keypoint_problem` is None."""
    return np.array([[np.nan if v is None else v for v in kp] for kp in person.keypoints], dtype=float)


def world_array(person: PersonKeypoints) -> np.ndarray | None:
    """(17, 3) float array of the pose model's 3D landmarks, null as NaN; None when absent or not
    17 triples."""
    w = person.world
    if w is None or len(w) != 17 or any(len(p) != 3 for p in w):
        return None
    return np.array([[np.nan if v is None else v for v in p] for p in w], dtype=float)


class StreamError(ValueError):
    """A stream that cannot be read at all (bad header, not JSON lines)."""

    def __init__(self, line: int, reason: str):
        super().__init__(f"line {line}: {reason}")
        self.line = line
        self.reason = reason


@dataclass(frozen=True)
class LineIssue:
    """A frame line that was skipped, with the reason; the stream goes on."""

    line: int
    reason: str


def _parse_json(text: str, line_no: int) -> object:
    if len(text) > MAX_LINE_BYTES:
        raise StreamError(line_no, f"line longer than {MAX_LINE_BYTES} bytes")
    try:
        # NaN / Infinity literals are accepted here and masked later, joint by joint.
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise StreamError(line_no, f"not valid JSON ({exc.msg} at column {exc.colno})") from None


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"]) or "line"
    return f"{where}: {err['msg']}"


def parse_header(text: str, line_no: int = 1) -> StreamHeader:
    data = _parse_json(text, line_no)
    if not isinstance(data, dict) or data.get("format") != FORMAT_NAME:
        raise StreamError(line_no, f'the first line must be a header with "format": "{FORMAT_NAME}"')
    if data.get("version") != FORMAT_VERSION:
        raise StreamError(line_no, f"unsupported version {data.get('version')!r}, expected {FORMAT_VERSION}")
    try:
        header = StreamHeader.model_validate(data)
    except ValidationError as exc:
        raise StreamError(line_no, f"bad header: {_first_error(exc)}") from None
    ids = [c.id for c in header.cameras]
    if len(set(ids)) != len(ids):
        raise StreamError(line_no, "camera ids must be unique")
    return header


def parse_frame(text: str, line_no: int, header: StreamHeader) -> FrameLine | LineIssue:
    """Parse one frame line. Invalid JSON is fatal (StreamError); a well-formed line with bad
    content is returned as a LineIssue so that the rest of the stream is still read."""
    data = _parse_json(text, line_no)
    if not isinstance(data, dict):
        return LineIssue(line_no, "a frame line must be a JSON object")
    try:
        frame = FrameLine.model_validate(data)
    except ValidationError as exc:
        return LineIssue(line_no, _first_error(exc))
    if frame.camera not in {c.id for c in header.cameras}:
        return LineIssue(line_no, f"unknown camera {frame.camera!r}")
    if not math.isfinite(frame.t):
        return LineIssue(line_no, "timestamp is not a finite number")
    return frame


@dataclass
class Stream:
    header: StreamHeader
    frames: list[FrameLine]
    issues: list[LineIssue]


def open_stream(
    path: Path | str,
    progress: Callable[[int], None] | None = None,
) -> tuple[StreamHeader, Iterator[FrameLine | LineIssue]]:
    """The header (read at once: a bad or missing one raises StreamError here), and an iterator
    over the frame lines that follow, each parsed or replaced by the issue that made it unusable.

    `progress`, if given, is called with the number of bytes read so far after each line.
    """
    lines = _numbered_lines(path, progress)
    for line_no, text in lines:
        header = parse_header(text, line_no)
        return header, (parse_frame(text, line_no, header) for line_no, text in lines)
    raise StreamError(1, "empty stream: no header line")


def _numbered_lines(path: Path | str, progress: Callable[[int], None] | None) -> Iterator[tuple[int, str]]:
    """(line number, text) of each non-blank line, read lazily."""
    done = 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line_no, raw in enumerate(fh, start=1):
            done += len(raw.encode("utf-8"))
            if progress is not None:
                progress(done)
            text = raw.strip()
            if text:
                yield line_no, text


def read_stream(path: Path | str) -> Stream:
    header, items = open_stream(path)
    frames: list[FrameLine] = []
    issues: list[LineIssue] = []
    for item in items:
        if isinstance(item, LineIssue):
            issues.append(item)
        else:
            frames.append(item)
    return Stream(header=header, frames=frames, issues=issues)


def _clean(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def write_stream(path: Path | str, header: StreamHeader, frames: list[FrameLine]) -> None:
    """Write a stream; non-finite coordinates are written as null (strict JSON)."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(header.model_dump_json(exclude_none=True) + "\n")
        for frame in frames:
            fh.write(frame_to_json(frame) + "\n")


def frame_to_json(frame: FrameLine) -> str:
    data = frame.model_dump(exclude_none=True)
    for person in data["people"]:
        person["keypoints"] = [[_clean(v) for v in kp] for kp in person["keypoints"]]
        if "world" in person:
            person["world"] = [[_clean(v) for v in p] for p in person["world"]]
    return json.dumps(data, separators=(",", ":"), allow_nan=False)


def json_schema() -> dict:
    """JSON Schema of a stream's lines (docs/stream-format.schema.json is generated from this)."""
    _, schema = models_json_schema([(StreamHeader, "validation"), (FrameLine, "validation")],
                                   ref_template="#/$defs/{model}")  # fmt: skip
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "Taiso keypoint stream (JSON Lines)",
        "description": "The first line is a StreamHeader, every further line a FrameLine.",
        **schema,
    }


if __name__ == "__main__":
    print(json.dumps(json_schema(), indent=2, ensure_ascii=False))
