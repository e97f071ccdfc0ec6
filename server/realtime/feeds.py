"""A phone's place in a live session (`CameraFeed`: its player slot and camera, pipeline, newest
pending input) and what it sends (`CaptureInput`); `choose_person` picks the player among the
people a frame shows."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from server.protocol.messages import FrameRef
from server.protocol.stream import CameraInfo
from server.realtime.connection import Connection
from server.realtime.estimation_link import Pipeline
from server.realtime.phone_clock import PhoneClock
from server.realtime.recorder import StreamRecorder

NO_PERSON = np.full((17, 3), np.nan)


def choose_person(people: list[np.ndarray]) -> np.ndarray:
    """The player is the person with most usable joints (finite and confident); none -> NaNs."""
    if not people:
        return NO_PERSON
    if len(people) == 1:
        return people[0]
    usable = [int((np.isfinite(p).all(axis=1) & (np.nan_to_num(p[:, 2]) >= 0.3)).sum()) for p in people]
    return people[int(np.argmax(usable))]


@dataclass
class CaptureInput:
    ref: str | None
    frame: FrameRef
    keypoints: np.ndarray | None = None  # (17, 3), or None when `jpeg` is to be detected first
    world: np.ndarray | None = None  # (17, 3) the phone pose model's 3D landmarks, when it sent them
    jpeg: bytes | None = None


@dataclass
class CameraFeed:
    """One phone's place: a player slot and camera, its pipeline, its newest pending input."""

    slot: int
    camera: CameraInfo
    pipeline: Pipeline
    resume_token: str
    conn: Connection | None
    primary: bool
    recorder: StreamRecorder | None = None
    pending: CaptureInput | None = None
    dropped: list[int] = field(default_factory=list)
    dropped_total: int = 0
    disconnect_epoch: int = 0
    last_prompt: float = -1.0
    detector: Any = None  # this stream's picture detector, made on its first picture
    calibration_saved: bool = False
    stored_source: str | None = None  # the source of the calibration stored at join, if any
    mode: str | None = None  # "keypoints" | "pictures": what the phone last sent
    clock: PhoneClock = field(default_factory=PhoneClock)  # its timestamps without clock jumps
