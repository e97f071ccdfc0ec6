"""A live session's one database writer.

Results are written as they happen, but never on the estimation path: a lane that waited for
sixteen commits at the end of a repetition held every frame behind it for tens of milliseconds.
Writes run in order on one background task. When the database cannot be reached (restarting,
network gone), the write is kept and retried with a growing pause, so a session outlives a
database restart without losing a result; the session itself never waits for it.
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from collections.abc import Awaitable, Callable

from server.db.engine import UNREACHABLE

log = logging.getLogger(__name__)
Write = Callable[[], Awaitable[object]]
RETRY_FIRST_S = 0.5
RETRY_MAX_S = 10.0


class ResultWriter:
    def __init__(self, name: str) -> None:
        self.name = name
        self._pending: deque[tuple[str, Write]] = deque()
        self._task: asyncio.Task | None = None

    @property
    def pending(self) -> int:
        return len(self._pending)

    def put(self, what: str, write: Write) -> None:
        """Queue a write (`what` names it in the log) and make sure the writer runs."""
        self._pending.append((what, write))
        if self._task is None or self._task.done():
            self._task = asyncio.create_task(self._run())

    async def _run(self) -> None:
        pause = RETRY_FIRST_S
        while self._pending:
            what, write = self._pending[0]
            try:
                await write()
            except UNREACHABLE as exc:  # keep it, try again
                log.warning(
                    "%s: database unavailable (%s); %d writes kept, retrying in %.1f s",
                    self.name,
                    type(exc.orig).__name__ if exc.orig else exc,
                    len(self._pending),
                    pause,
                )
                await asyncio.sleep(pause)
                pause = min(pause * 2, RETRY_MAX_S)
                continue
            except Exception:  # a write the database refuses would be refused again
                log.exception("%s: could not store %s; dropped", self.name, what)
            self._pending.popleft()
            pause = RETRY_FIRST_S

    async def flush(self, timeout: float) -> int:
        """Wait up to `timeout` for the queued writes; returns how many are still pending (the
        writer goes on retrying them)."""
        if self._task is not None and not self._task.done():
            await asyncio.wait({self._task}, timeout=timeout)
        if self._pending:
            log.error(
                "%s: %d writes not stored yet (database unavailable); still retrying", self.name, len(self._pending)
            )
        return len(self._pending)
