"""A game room under supervision: its first exception ends that game, not the session's loops.

Without it, one exception in a room's `state` killed the session's snapshot loop for good (the
game clock stopped, displays froze, nothing was logged), and one in `on_pose` was swallowed on
every frame. Now the fault is logged with the session, `on_fault` is called once (the hub ends the
game with `game_failed`: results so far stored, phones and displays told), and the room is not
driven any more: displays keep its last state. `dispose` and `drain` are still tried (guarded), so
that what the room finished before the fault is stored.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from server.games.room import PlayerInfo, PoseInput, Room, RoomOutput

log = logging.getLogger(__name__)


class GuardedRoom:
    def __init__(self, room: Room, session_id: int, on_fault: Callable[[], None]) -> None:
        self._room = room
        self._session_id = session_id
        self._on_fault = on_fault
        self.failed = False
        self._last_state: tuple[list, dict[str, Any]] = ([], {})

    @property
    def game(self) -> str:
        return self._room.game

    def _call(self, name: str, default: Any, *args: Any, after_fault: bool = False) -> Any:
        if self.failed and not after_fault:
            return default
        try:
            return getattr(self._room, name)(*args)
        except Exception:
            log.exception(
                "session %s: the %s room failed in %s", self._session_id, getattr(self._room, "game", "?"), name
            )
            if not self.failed:
                self.failed = True
                self._on_fault()
            return default

    def on_join(self, player: PlayerInfo, now: float) -> None:
        self._call("on_join", None, player, now)

    def on_disconnect(self, slot: int, now: float) -> None:
        self._call("on_disconnect", None, slot, now)

    def on_reconnect(self, slot: int, now: float) -> None:
        self._call("on_reconnect", None, slot, now)

    def on_leave(self, slot: int, now: float) -> None:
        self._call("on_leave", None, slot, now)

    def on_pose(self, pose: PoseInput, now: float) -> None:
        self._call("on_pose", None, pose, now)

    def tick(self, now: float) -> None:
        self._call("tick", None, now)

    def state(self, now: float) -> tuple[list, dict[str, Any]]:
        self._last_state = self._call("state", self._last_state, now)
        return self._last_state

    def drain(self) -> RoomOutput:
        return self._call("drain", RoomOutput(), after_fault=True)

    def dispose(self, now: float) -> None:
        self._call("dispose", None, now, after_fault=True)

    def __getattr__(self, name: str) -> Any:
        """A game's own actions (pause, resume, …), guarded the same way."""
        attr = getattr(self._room, name)
        if not callable(attr):
            return attr
        return lambda *args: self._call(name, None, *args)
