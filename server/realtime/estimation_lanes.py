"""Estimation lanes of a live session: each lane (a worker process, or the one estimation thread)
takes the newest pending input of its feeds as soon as it is free, in one batch, and hands the
results back (`deliver`). Lanes run independently: a frame never waits for another lane's batch,
and a bad frame never stops the session (errors are delivered as results)."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from concurrent.futures import Executor
from typing import Any, cast

import numpy as np

from server.realtime.estimation_link import FrameDetectors, PictureError, detect_people
from server.realtime.estimation_pool import EstimationPool, RemotePipeline
from server.realtime.feeds import CameraFeed, CaptureInput, choose_person

log = logging.getLogger(__name__)
Batch = list[tuple[CameraFeed, CaptureInput]]


class EstimationLanes:
    def __init__(
        self,
        session_id: int,
        feeds: dict[tuple[int, str], CameraFeed],
        executor: Executor,
        detectors: FrameDetectors,
        deliver: Callable[[Batch, list[Any]], None],
    ) -> None:
        self.session_id = session_id
        self.feeds = feeds
        self.executor = executor
        self.detectors = detectors
        self._deliver = deliver
        self._wake = asyncio.Event()
        self._tasks: set[asyncio.Task] = set()
        self.closed = False

    def wake(self) -> None:
        """New input is pending."""
        self._wake.set()

    def close(self) -> None:
        """Estimates still in flight are not delivered any more; `run` ends."""
        self.closed = True
        for task in self._tasks:
            task.cancel()
        self._wake.set()

    def _batch(self, batch: Batch) -> list[Any]:
        """Runs on an estimation thread: detect (pictures), then push through the pipelines —
        in one round trip to the lane's worker process when they live in one. Errors are returned, not raised:
        a bad frame must never stop the session."""
        keypoints: list[np.ndarray | Exception] = []
        for feed, item in batch:
            if item.keypoints is not None:
                keypoints.append(item.keypoints)
                continue
            try:
                if feed.detector is None:
                    feed.detector = self.detectors.for_stream()
                keypoints.append(choose_person(detect_people(feed.detector, item.jpeg or b"")))
            except PictureError as exc:
                keypoints.append(exc)
            except Exception as exc:
                log.exception("detection failed for session %s slot %s", self.session_id, feed.slot)
                keypoints.append(exc)
        ready = [(i, kp) for i, kp in enumerate(keypoints) if not isinstance(kp, Exception)]
        out: list[Any] = list(keypoints)
        if ready and isinstance(batch[ready[0][0]][0].pipeline, RemotePipeline):
            try:
                events = EstimationPool.push_group(
                    [
                        (cast(RemotePipeline, batch[i][0].pipeline), kp, batch[i][1].frame.t, batch[i][1].world)
                        for i, kp in ready
                    ]
                )
            except Exception as exc:
                events = [exc] * len(ready)
            for (i, _), ev in zip(ready, events, strict=True):
                out[i] = ev
            return out
        for i, kp in ready:
            feed, item = batch[i]
            try:
                out[i] = feed.pipeline.push(kp, item.frame.t, item.world)
            except Exception as exc:
                log.exception("estimation failed for session %s slot %s", self.session_id, feed.slot)
                out[i] = exc
        return out

    def lane(self, feed: CameraFeed) -> int:
        """The estimator a feed's frames run on: its worker process, or the one estimation thread."""
        pipeline = feed.pipeline
        return id(pipeline.worker) if isinstance(pipeline, RemotePipeline) else 0

    async def run(self) -> None:
        """Hand each idle lane (a worker process, or the estimation thread) the newest pending
        input of its feeds. Lanes run independently: a frame never waits for another lane's batch."""
        busy: set[int] = set()
        while not self.closed:
            await self._wake.wait()
            self._wake.clear()
            lanes: dict[int, Batch] = {}
            for feed in list(self.feeds.values()):
                if feed.pending is not None and (lane := self.lane(feed)) not in busy:
                    lanes.setdefault(lane, []).append((feed, feed.pending))
                    feed.pending = None
            for lane, batch in lanes.items():
                busy.add(lane)
                task = asyncio.create_task(self._run_lane(lane, batch, busy))
                self._tasks.add(task)
                task.add_done_callback(self._tasks.discard)

    async def _run_lane(self, lane: int, batch: Batch, busy: set[int]) -> None:
        try:
            events = await asyncio.get_running_loop().run_in_executor(self.executor, self._batch, batch)
            self._deliver(batch, events)
        except Exception:  # a failed batch loses its frames, never the session
            log.exception("estimation batch failed in session %s", self.session_id)
        finally:
            busy.discard(lane)
            self._wake.set()  # input that arrived meanwhile
