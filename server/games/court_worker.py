"""The boccia court on its own thread (`CourtWorker`), so that tracking and a real driver's
blocking Bluetooth commands never hold up the server's event loop; `aim_balls` aims the balls."""

from __future__ import annotations

import threading
from collections.abc import Callable

from server.games.robots.aiming import AimResult
from server.games.robots.court import CourtEvent, CourtSnapshot, RobotCourt


class CourtWorker:
    """Ticks a `RobotCourt` on its own thread, at the pace its camera delivers frames, so that tracking
    (and a real driver's blocking Bluetooth commands) never hold up the server's event loop. The
    room queues commands (`call`) and aiming requests (`aim`) and takes the newest snapshot and
    every court event since its last look (`take`)."""

    def __init__(self, court: RobotCourt):
        self.court = court
        self._lock = threading.Lock()
        self._commands: list[Callable[[], None]] = []
        self._aim: list[tuple[list[str] | None]] = []
        self._aimed: list[list[AimResult] | None] = []
        self._snap: CourtSnapshot | None = None
        self._events: list[CourtEvent] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="boccia-court")

    def start(self) -> None:
        self._thread.start()

    def call(self, command: Callable[[], None]) -> None:
        with self._lock:
            self._commands.append(command)

    def aim(self, robots: list[str] | None) -> None:
        with self._lock:
            self._aim.append((robots,))

    def take(self) -> tuple[CourtSnapshot | None, list[CourtEvent], list[list[AimResult] | None]]:
        with self._lock:
            events, aimed, self._events, self._aimed = self._events, self._aimed, [], []
            return self._snap, events, aimed

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                commands, aims, self._commands, self._aim = self._commands, self._aim, [], []
            for command in commands:
                command()
            for (robots,) in aims:
                result = aim_balls(self.court, robots)
                with self._lock:
                    self._aimed.append(result)
            snap = self.court.tick()  # the frame source sets the pace (a camera device; the paced simulation)
            with self._lock:
                self._snap = snap
                self._events.extend(snap.events)
        self.court.halt()


def aim_balls(court: RobotCourt, robots: list[str] | None) -> list[AimResult] | None:
    """Aim `robots` (all when None); None when the camera failed while aiming."""
    try:
        return court.calibrate(robots)
    except RuntimeError:
        return None
