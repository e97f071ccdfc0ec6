"""Who is lingering in front of the big screen now, per centre, from the depth watchers' reports.

In memory: it is "now" only. A watcher reports at least every few seconds; one not heard from for
STALE_S (stopped, unplugged, network gone) counts as seeing nobody, so a dead watcher never leaves
a screen inviting nobody. A kiosk display that no session has attached yet belongs to no centre:
it follows every watcher of this server (one centre per server is the usual set-up).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

STALE_S = 10.0


@dataclass
class _Seen:
    centre_id: int
    interested: int
    at: float


class VisitorPresence:
    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._by_watcher: dict[int, _Seen] = {}

    def report(self, watcher_id: int, centre_id: int, interested: int) -> None:
        self._by_watcher[watcher_id] = _Seen(centre_id, interested, self._clock())

    def forget(self, watcher_id: int) -> None:
        self._by_watcher.pop(watcher_id, None)

    def attract(self, centre_id: int | None) -> bool:
        """Whether an interested person is in front of a screen of this centre (None: any centre's)."""
        now = self._clock()
        return any(
            s.interested > 0 and now - s.at <= STALE_S and centre_id in (None, s.centre_id)
            for s in self._by_watcher.values()
        )
