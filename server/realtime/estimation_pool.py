"""Estimation in worker processes, so that several players' pipelines run on several cores.

The numerical kernels hold the GIL, so threads cannot run two pipelines at once. Each worker
process owns the pipelines created on it (their tracking state stays there); the hub sends a
worker all of its pending frames in one round trip and waits for the pose events. Enabled with
`TAISO_ESTIMATION_PROCESSES` > 0; 0 keeps every pipeline on the hub's estimation thread.
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing as mp
import threading
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from server.protocol.stream import CameraInfo
from server.realtime.estimation_link import PipelineFactory, warm_up
from server.realtime.heap import freeze_startup_heap


def _serve(conn: Connection, factory: PipelineFactory) -> None:
    """Worker main loop: (op, args) in, ("ok", value) or ("error", exception) out."""
    pipelines: dict[int, Any] = {}
    warm_up(factory)
    freeze_startup_heap()
    while True:
        op, args = conn.recv()
        try:
            if op == "stop":
                conn.send(("ok", None))
                return
            if op == "create":
                key, template, seed, camera = args
                pipelines[key] = factory(template, seed, camera)
                value: Any = None
            elif op == "push_many":
                value = []
                for key, keypoints, t, world in args:
                    try:
                        value.append(pipelines[key].push(keypoints, t, world))
                    except Exception as exc:  # one bad frame must not fail the others
                        value.append(exc)
            elif op == "recalibrate":
                value = pipelines[args].recalibrate()
            elif op == "calibration":
                value = pipelines[args].calibration
            elif op == "measured":
                value = pipelines[args].measured
            elif op == "use_measures":
                key, measures = args
                value = pipelines[key].use_measures(measures)
            elif op == "drop":
                value = pipelines.pop(args, None) is not None
            else:
                raise ValueError(f"unknown operation {op!r}")
            conn.send(("ok", value))
        except Exception as exc:
            conn.send(("error", exc))


class _Worker:
    def __init__(self, ctx: Any, factory: PipelineFactory) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, factory), daemon=True, name="taiso-estimation")
        self.process.start()
        child.close()
        self.lock = threading.Lock()
        self.pipelines = 0

    def call(self, op: str, args: Any = None) -> Any:
        with self.lock:
            self.conn.send((op, args))
            status, value = self.conn.recv()
        if status == "error":
            raise value
        return value


class RemotePipeline:
    """A pipeline living in a worker process (same methods as a local one)."""

    def __init__(self, worker: _Worker, key: int) -> None:
        self.worker = worker
        self.key = key

    def push(self, keypoints: np.ndarray, t: float, world: np.ndarray | None = None) -> Any:
        return self.worker.call("push_many", [(self.key, keypoints, t, world)])[0]

    def recalibrate(self) -> None:
        self.worker.call("recalibrate", self.key)

    @property
    def calibration(self) -> Any:
        return self.worker.call("calibration", self.key)

    @property
    def measured(self) -> Any:
        return self.worker.call("measured", self.key)

    def use_measures(self, measures: Any) -> None:
        self.worker.call("use_measures", (self.key, measures))

    def close(self) -> None:
        self.worker.call("drop", self.key)
        self.worker.pipelines -= 1


class EstimationPool:
    def __init__(self, processes: int, factory: PipelineFactory) -> None:
        ctx = mp.get_context("spawn")  # no fork from a threaded server
        self.workers = [_Worker(ctx, factory) for _ in range(processes)]
        self._keys = itertools.count()

    def factory(self, template: str | None, seed: int, camera: CameraInfo) -> RemotePipeline:
        """Create a pipeline on the worker with the fewest."""
        worker = min(self.workers, key=lambda w: w.pipelines)
        key = next(self._keys)
        worker.call("create", (key, template, seed, camera))
        worker.pipelines += 1
        return RemotePipeline(worker, key)

    @staticmethod
    def push_group(items: list[tuple[RemotePipeline, np.ndarray, float, np.ndarray | None]]) -> list[Any]:
        """Push frames (pipeline, keypoints, t, world landmarks) that all live on one worker, in one round trip."""
        if not items:
            return []
        return items[0][0].worker.call("push_many", [(p.key, kp, t, w) for p, kp, t, w in items])

    def close(self) -> None:
        for w in self.workers:
            if w.process.is_alive():
                with contextlib.suppress(EOFError, OSError):
                    w.call("stop")
            w.process.join(timeout=10)
            if w.process.is_alive():
                w.process.kill()
