"""A live session's one numbered event stream: every event of its room, of every kind (the
players', the game's, the session's own `session_ended`), numbered from 1 without gaps. The last
`size` are kept, so that a display that subscribes again with `last_seq` is sent every one since."""

from __future__ import annotations

from collections import deque
from typing import Any

from server.protocol.messages import RoomEvent


class EventStream:
    def __init__(self, size: int) -> None:
        self.seq = 0  # the newest event's number
        self._events: deque[RoomEvent] = deque(maxlen=size)

    def add(self, kind: str, slot: int | None, data: dict[str, Any]) -> RoomEvent:
        self.seq += 1
        event = RoomEvent(seq=self.seq, kind=kind, player=slot, data=data)  # type: ignore[arg-type]
        self._events.append(event)
        return event

    def cursor(self, last_seq: int | None) -> int:
        """Where a subscribing display starts: after `last_seq`, or from now on."""
        return self.seq if last_seq is None else min(last_seq, self.seq)

    def since(self, cursor: int) -> list[RoomEvent]:
        """The kept events after `cursor`, in order."""
        return [e for e in self._events if e.seq > cursor]
