"""Wrong passwords at `POST /api/auth/token` (and so at the dashboard's form, which signs in
through it): after a few refusals in a minute, the user name and the address each wait.

Per address, so that one tablet guessing many names is stopped; per user name, so that many
addresses (or a proxy's one) guessing one account are. The price of the second is that someone
who knows a user name can keep that account waiting a minute at a time; a minute is short enough
for a centre. In memory, per server process (docs/server.md).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable

MAX_KEYS = 10_000  # bounded memory under a spray of addresses or names


class SignInLimit:
    """At most `failures` refused sign-ins per `window_s` per address and per user name."""

    def __init__(self, failures: int = 5, window_s: float = 60.0,
                 clock: Callable[[], float] = time.monotonic):
        self.failures, self.window_s, self.clock = failures, window_s, clock
        self._seen: dict[str, deque[float]] = {}

    def _recent(self, key: str) -> deque[float]:
        times = self._seen.setdefault(key, deque())
        while times and self.clock() - times[0] > self.window_s:
            times.popleft()
        return times

    def _keys(self, address: str, username: str) -> tuple[str, str]:
        return f"address:{address}", f"user:{username.strip().lower()}"

    def retry_after(self, address: str, username: str) -> int | None:
        """Whole seconds until another try is allowed, or None when it is allowed now."""
        waits = []
        for key in self._keys(address, username):
            times = self._recent(key)
            if len(times) >= self.failures:
                waits.append(times[-self.failures] + self.window_s - self.clock())
        return max(1, math.ceil(max(waits))) if waits else None

    def failed(self, address: str, username: str) -> None:
        for key in self._keys(address, username):
            self._recent(key).append(self.clock())
        if len(self._seen) > MAX_KEYS:
            for key in list(self._seen):
                if not self._recent(key):
                    del self._seen[key]
            while len(self._seen) > MAX_KEYS:  # a spray within one window: forget the oldest keys
                del self._seen[next(iter(self._seen))]
