"""Wrong passwords at `POST /api/auth/token` (and so at the dashboard's form, which signs in
through it): after a few refusals in a minute, the user name and the address each wait.

Per address, so that one tablet guessing many names is stopped; per user name, so that many
addresses (or a proxy's one) guessing one account are. A try is counted *before* its password is
checked (`reserve`) and uncounted when it succeeds: checking first and counting afterwards let 44
of 60 parallel guesses through a limit of 5 (issue 17).

The per-name limit would let anyone who knows a user name keep that account waiting; an address
the account signed in from before (in this process) is spared the per-name limit, so a centre's
own tablets keep working while someone elsewhere guesses (its per-address limit still holds). In
memory, per server process (docs/server.md).
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable

MAX_KEYS = 10_000  # bounded memory under a spray of addresses or names


def _name(username: str) -> str:
    return username.strip().lower()


class SignInLimit:
    """At most `failures` refused sign-ins per `window_s` per address and per user name."""

    def __init__(self, failures: int = 5, window_s: float = 60.0, clock: Callable[[], float] = time.monotonic):
        self.failures, self.window_s, self.clock = failures, window_s, clock
        self._seen: dict[str, deque[float]] = {}
        self._known: OrderedDict[tuple[str, str], None] = OrderedDict()  # (address, name) that signed in
        self._lock = threading.Lock()  # sign-ins run on the server's thread pool

    def _recent(self, key: str) -> deque[float]:
        times = self._seen.setdefault(key, deque())
        while times and self.clock() - times[0] > self.window_s:
            times.popleft()
        return times

    def _keys(self, address: str, username: str) -> list[str]:
        keys = [f"address:{address}"]
        if (address, _name(username)) not in self._known:
            keys.append(f"user:{_name(username)}")
        return keys

    def _wait(self, keys: list[str]) -> int | None:
        waits = []
        for key in keys:
            times = self._recent(key)
            if len(times) >= self.failures:
                waits.append(times[-self.failures] + self.window_s - self.clock())
        return max(1, math.ceil(max(waits))) if waits else None

    def retry_after(self, address: str, username: str) -> int | None:
        """Whole seconds until another try is allowed, or None when it is allowed now."""
        with self._lock:
            return self._wait(self._keys(address, username))

    def reserve(self, address: str, username: str) -> int | None:
        """Atomically: the seconds to wait, or None after counting this try as a refusal (call
        `succeeded` if the password turns out right)."""
        with self._lock:
            keys = self._keys(address, username)
            wait = self._wait(keys)
            if wait is not None:
                return wait
            for key in keys:
                self._recent(key).append(self.clock())
            self._forget_some()
            return None

    def succeeded(self, address: str, username: str) -> None:
        """Uncount the reserved try, and remember the address as one this account signs in from."""
        with self._lock:
            for key in self._keys(address, username):  # the keys `reserve` counted
                times = self._seen.get(key)
                if times:
                    times.pop()
            self._known[(address, _name(username))] = None
            self._known.move_to_end((address, _name(username)))
            while len(self._known) > MAX_KEYS:
                self._known.popitem(last=False)

    def _forget_some(self) -> None:
        if len(self._seen) > MAX_KEYS:
            for key in list(self._seen):
                if not self._recent(key):
                    del self._seen[key]
            while len(self._seen) > MAX_KEYS:  # a spray within one window: forget the oldest keys
                del self._seen[next(iter(self._seen))]
