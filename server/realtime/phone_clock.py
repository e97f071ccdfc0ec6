"""A phone's timestamps as the session uses them: its own clock, minus the jumps.

Rooms measure repetitions and durations on the phone's clock (`t`). A phone whose clock is set
while it films (network time, a user, a reboot of the page) jumped by years, and that jump was
stored as a result's duration (31,700 years). Each step between two frames is therefore taken as
the phone says only when it is plausible: not backwards, and not more than `JUMP_S` ahead of the
time that passed on the server between their arrivals. Otherwise the clock goes on at the
server's pace from where it was. A replay faster than real time (`taiso replay --speed 0`) stays
as recorded, as long as no single step of the recording runs `JUMP_S` ahead.
"""

from __future__ import annotations

import math

JUMP_S = 10.0  # a step this far ahead of the server's elapsed time is a clock jump
MAX_ABS_T = 1e9  # about 31 years: beyond it a first timestamp is taken as 0 (double precision)


class PhoneClock:
    def __init__(self) -> None:
        self._last: tuple[float, float, float] | None = None  # phone t, server time, session t

    def session_time(self, t: float, server_now: float) -> float:
        """The session's timestamp for a frame the phone stamped `t`, arriving at `server_now`."""
        if not math.isfinite(t):
            raise ValueError("a timestamp must be finite")
        if self._last is None:
            out = t if abs(t) <= MAX_ABS_T else 0.0
        else:
            last_t, last_now, last_out = self._last
            step = t - last_t
            elapsed = max(0.0, server_now - last_now)
            if not 0.0 <= step <= elapsed + JUMP_S:
                step = min(elapsed, JUMP_S)
            out = last_out + step
        self._last = (t, server_now, out)
        return out
