"""Wrong passwords at the dashboard's sign-in: after a few refusals in a minute, an address waits.

The REST endpoint has no limit of its own yet (docs/dashboard.md lists it for the API), so the
dashboard refuses further tries itself, before any password is checked.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable


class SignInLimit:
    """At most `failures` refused sign-ins per `window_s` from one address."""

    def __init__(self, failures: int = 5, window_s: float = 60.0,
                 clock: Callable[[], float] = time.monotonic):
        self.failures, self.window_s, self.clock = failures, window_s, clock
        self._seen: dict[str, deque[float]] = {}

    def _recent(self, address: str) -> deque[float]:
        times = self._seen.setdefault(address, deque())
        while times and self.clock() - times[0] > self.window_s:
            times.popleft()
        return times

    def blocked(self, address: str) -> bool:
        return len(self._recent(address)) >= self.failures

    def failed(self, address: str) -> None:
        self._recent(address).append(self.clock())
        if len(self._seen) > 10_000:  # bounded memory under a spray of addresses
            for key in [k for k, v in self._seen.items() if not v][:5_000]:
                del self._seen[key]
