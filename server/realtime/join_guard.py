"""Counts refused join codes per client address, so that codes cannot be guessed (one job of the
session hub: `SessionHub.join_guard`)."""

from __future__ import annotations

import time
from collections import deque


class JoinGuard:
    """Counts refused join codes per client address over the last minute."""

    def __init__(self, per_minute: int) -> None:
        self.per_minute = per_minute
        self._failures: dict[str, deque[float]] = {}
        self._checking: dict[str, int] = {}  # codes of an address being looked up right now

    def _recent(self, address: str) -> deque[float]:
        times = self._failures.pop(address, deque())
        now = time.monotonic()
        while times and now - times[0] > 60.0:
            times.popleft()
        if times:  # addresses without recent failures are forgotten
            self._failures[address] = times
        return times

    def reserve(self, address: str) -> bool:
        """Take a try before the code is looked up (checked and counted in one step, so parallel
        guesses cannot all pass the check): False when the address has none left. Every True
        is followed by `release` once the look-up is done (and `failed` if the code was wrong)."""
        if len(self._recent(address)) + self._checking.get(address, 0) >= self.per_minute:
            return False
        self._checking[address] = self._checking.get(address, 0) + 1
        return True

    def release(self, address: str) -> None:
        left = self._checking.pop(address, 0) - 1
        if left > 0:
            self._checking[address] = left

    def failed(self, address: str) -> None:
        times = self._recent(address)
        times.append(time.monotonic())
        self._failures[address] = times
