"""A depth camera watching the play area, as a client of the server (`taiso depth watch`).

`VisitWatch` turns depth frames into events with the people tracker of thesis §5.3 (foreground,
GA detection, tracking; "interested" after d_t frames): a person arrived, became interested, left.
`Reporter` sends them with the counts of people seen and interested now to the server's
`POST /api/depth-watchers/report` (docs/depth.md). Only those numbers leave this machine, never a
depth image. A server that cannot be reached keeps the events waiting for the next report.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import httpx
import numpy as np

from server.estimation.depth.foreground import Foreground
from server.estimation.depth.frames import DepthFrame, frame_problem, point_cloud
from server.estimation.people.detection import DetectionConfig, PeopleDetector, Region
from server.estimation.people.tracking import PeopleTracker, TrackingConfig

HEARTBEAT_S = 2.0  # a report at least this often (the server forgets a silent watcher after 10 s)
CLUSTER_RADIUS_MM = 400.0  # the radius at which detection counted right on every scene (docs/depth.md)
LINGER_S = 4.0  # seen this long: "interested"; walking past 3 m away at 1 m/s is about 3 s in view


class WatchRefused(RuntimeError):
    """The server refused the watcher for good (its token, or an answer it cannot use)."""


@dataclass
class VisitWatch:
    region: Region = field(default_factory=Region)
    seed: int = 0
    fps: float = 15.0
    linger_s: float = LINGER_S
    background: np.ndarray | None = None
    in_view: int = 0
    interested: int = 0
    last_problem: str | None = None

    def __post_init__(self) -> None:
        self.foreground = Foreground()
        if self.background is not None:
            self.foreground.set_background(self.background)
        self.detector = PeopleDetector(self.region, DetectionConfig(radius_mm=CLUSTER_RADIUS_MM), self.seed)
        # the thesis's d_t = 7 frames is under half a second at a camera's rate: a time instead
        self.tracker = PeopleTracker(TrackingConfig(interested_after=max(7, round(self.linger_s * self.fps))))
        self._seen: set[int] = set()
        self._interested: set[int] = set()

    def push(self, frame: DepthFrame) -> list[dict]:
        """This frame's events; a frame that cannot be used changes nothing (`last_problem` says why)."""
        self.last_problem = frame_problem(frame)
        if self.last_problem is not None:
            return []
        mask = self.foreground.mask(frame.depth_mm)
        if mask is None:
            return []
        targets = self.tracker.update(self.detector.detect(point_cloud(frame.depth_mm, frame.intrinsics, mask)))
        now = {t.id for t in targets}
        keen = {t.id for t in self.tracker.interested()}
        events = (
            [{"event": "arrived", "person": i} for i in sorted(now - self._seen)]
            + [{"event": "interested", "person": i} for i in sorted(keen - self._interested)]
            + [{"event": "left", "person": i} for i in sorted(self._seen - now)]
        )
        self._seen, self._interested = now, keen
        self.in_view, self.interested = len(now), len(keen)
        return events


class Reporter:
    """Reports to the server over HTTP(S); `send` is cheap to call every frame."""

    def __init__(self, server: str, token: str, verify: bool | str = True, client: httpx.Client | None = None):
        self.url = server.rstrip("/") + "/api/depth-watchers/report"
        self._client = client or httpx.Client(timeout=5.0, verify=verify)
        self._token = token
        self._pending: list[dict] = []
        self._last = -HEARTBEAT_S
        self.unreachable: str | None = None  # why the last report did not get through
        self.counted = {"visitors": 0, "interested": 0}

    def send(self, events: list[dict], in_view: int, interested: int, force: bool = False) -> bool:
        """Report now if there are events or a heartbeat is due; True when a report got through."""
        self._pending.extend(events)
        now = time.monotonic()
        if not (self._pending or force or now - self._last >= HEARTBEAT_S):
            return False
        self._last = now
        events = self._pending[:500]
        body = {"in_view": in_view, "interested": interested, "events": events}
        try:
            answer = self._client.post(self.url, json=body, headers={"Authorization": f"Bearer {self._token}"})
        except httpx.HTTPError as exc:
            self.unreachable = f"{type(exc).__name__}: {exc}"
            return False
        if answer.status_code in (401, 403, 404, 422):
            raise WatchRefused(_refusal(answer))
        if answer.status_code != 200:  # 503 (database restarting) and alike: try again later
            self.unreachable = f"HTTP {answer.status_code}"
            return False
        counted = answer.json()
        self.counted["visitors"] += counted["visitors"]
        self.counted["interested"] += counted["interested"]
        del self._pending[: len(events)]
        self.unreachable = None
        return True

    def close(self) -> None:
        self._client.close()


def _refusal(answer: httpx.Response) -> str:
    try:
        detail = answer.json()["detail"]
        return f"{detail['code']}: {detail['message']}"
    except (ValueError, KeyError, TypeError):
        return f"HTTP {answer.status_code} from {answer.url}"
