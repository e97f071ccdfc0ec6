"""The watcher's events (issue 20): someone who lingers becomes "interested", someone walking past
does not; bad frames change nothing; the reporter keeps events while the server is away."""

from __future__ import annotations

import json

import httpx
import numpy as np

from server.estimation.depth.frames import DepthFrame
from server.estimation.people.visit import VisitScene
from server.realtime.depth_watcher import LINGER_S, Reporter, VisitWatch


def scripted(xs: list[float | None], fps: float = 10.0) -> list[tuple[int, str]]:
    """The watcher's events when the detector finds one person at these x (mm; None: nobody)."""
    scene = VisitScene()
    background = scene.background()
    watch = VisitWatch(fps=fps, background=background)
    positions = iter(xs)
    watch.detector.detect = lambda _points: (
        np.zeros((0, 2)) if (x := next(positions)) is None else np.array([[x, 3000.0]])
    )
    seen = []
    for i in range(len(xs)):
        seen += [(i, e["event"]) for e in watch.push(DepthFrame(background, scene.intrinsics, i / fps, i))]
    return seen


def test_a_lingering_visitor_is_interested_and_a_passer_by_is_not():
    # 10 frames/s; walking at 1 m/s is 100 mm a frame
    lingering = [None] * 3 + [400.0 + 100 * i for i in range(15)] + [1900.0] * 40 + [None] * 6
    events = scripted(lingering)
    assert [e for _, e in events] == ["arrived", "interested", "left"]
    (arrived, _), (interested, _), (left, _) = events
    assert arrived == 3 + 2  # confirmed after 3 frames in a row
    assert interested == 3 + round(LINGER_S * 10) - 1  # seen for LINGER_S
    assert left == 3 + 55 + 5 - 1  # dropped after 5 frames unseen
    passing = [None] * 3 + [100.0 * i for i in range(35)] + [None] * 6  # 3.5 s in view
    assert [e for _, e in scripted(passing)] == ["arrived", "left"]
    missed = [None] * 3 + [1900.0] * 20 + [None] * 3 + [1900.0] * 30 + [None] * 6  # a gap of 3 frames
    assert [e for _, e in scripted(missed)] == ["arrived", "interested", "left"]


def test_bad_frames_change_nothing():
    scene = VisitScene(fps=5)
    watch = VisitWatch(fps=5, background=scene.background())
    k = scene.intrinsics
    for depth in (
        np.zeros((k.height, k.width), np.uint16),
        np.zeros((3, 3), np.uint16),
        np.full((k.height, k.width), 60000, np.uint16),
        np.ones((k.height, k.width), np.float32),
    ):
        assert watch.push(DepthFrame(depth, k, 0.0)) == [] and watch.last_problem is not None
    assert watch.in_view == 0


def test_the_reporter_keeps_events_while_the_server_is_away():
    answers = []

    def server(request: httpx.Request) -> httpx.Response:
        if not answers:
            answers.append("down")
            raise httpx.ConnectError("refused", request=request)
        body = json.loads(request.content)
        answers.append(body)
        return httpx.Response(
            200,
            json={
                "day": "2026-12-20",
                "visitors": sum(e["event"] == "arrived" for e in body["events"]),
                "interested": 0,
            },
        )

    reporter = Reporter("http://centre", "t", client=httpx.Client(transport=httpx.MockTransport(server)))
    assert not reporter.send([{"event": "arrived", "person": 0}], 1, 0)
    assert reporter.unreachable and "ConnectError" in reporter.unreachable
    assert reporter.send([{"event": "arrived", "person": 1}], 2, 0)
    assert answers[1]["events"] == [{"event": "arrived", "person": 0}, {"event": "arrived", "person": 1}]
    assert reporter.counted["visitors"] == 2 and reporter.unreachable is None
    assert not reporter.send([], 2, 0)  # nothing new and no heartbeat due
