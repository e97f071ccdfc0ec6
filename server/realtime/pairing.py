"""Kiosk displays that pair themselves (docs/display.md, "A display that pairs itself").

A display started with only the server's address sends its own random key (kept on the display
PC) to `POST /api/displays/pair` every few seconds and gets a six-digit pairing code, which it
shows large. Staff type that code on a session's dashboard page: the display is then attached to
the session (and to the staff's centre), sees the session id in its next answer and subscribes to
`/ws/display` with its key as the token. Staff move it to the next session the same way, or with
one button on that session's page; it keeps its code while it runs.

In memory, on purpose: a pairing lasts a class, and after a server restart the display simply shows
a code again. Bounded: entries not heard from for FORGET_AFTER_S are dropped, and at most LIMIT
unattached displays are kept (the oldest goes), since anyone on the network may ask for a code.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass

CODE_DIGITS = 6
FORGET_AFTER_S = 600.0
LIMIT = 200


@dataclass
class PairedDisplay:
    code: str
    key_digest: str
    last_seen: float
    centre_id: int | None = None
    session_id: int | None = None


def _digest(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


class DisplayPairings:
    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._by_key: dict[str, PairedDisplay] = {}

    def poll(self, key: str) -> PairedDisplay:
        """A display asking: its entry (made with a new code on its first poll)."""
        now = self._clock()
        self._forget(now)
        digest = _digest(key)
        entry = self._by_key.get(digest)
        if entry is None:
            waiting = [e for e in self._by_key.values() if e.session_id is None]
            if len(waiting) >= LIMIT:
                del self._by_key[min(waiting, key=lambda e: e.last_seen).key_digest]
            entry = PairedDisplay(self._new_code(), digest, now)
            self._by_key[digest] = entry
        entry.last_seen = now
        return entry

    def attach(self, code: str, centre_id: int, session_id: int) -> PairedDisplay | None:
        """Staff of `centre_id` put the display showing `code` on `session_id`; None for an unknown
        code or a display another centre has attached."""
        self._forget(self._clock())
        entry = next((e for e in self._by_key.values() if hmac.compare_digest(e.code, code)), None)
        if entry is None or entry.centre_id not in (None, centre_id):
            return None
        entry.centre_id, entry.session_id = centre_id, session_id
        return entry

    def of_centre(self, centre_id: int) -> list[PairedDisplay]:
        self._forget(self._clock())
        return sorted((e for e in self._by_key.values() if e.centre_id == centre_id), key=lambda e: e.code)

    def may_watch(self, key: str, session_id: int) -> bool:
        entry = self._by_key.get(_digest(key))
        return entry is not None and entry.session_id == session_id

    def _new_code(self) -> str:
        taken = {e.code for e in self._by_key.values()}
        while True:
            code = f"{secrets.randbelow(10**CODE_DIGITS):0{CODE_DIGITS}d}"
            if code not in taken:
                return code

    def _forget(self, now: float) -> None:
        for digest in [d for d, e in self._by_key.items() if now - e.last_seen > FORGET_AFTER_S]:
            del self._by_key[digest]
