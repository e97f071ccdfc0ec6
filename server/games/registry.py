"""Game names → room classes, and hub-ready factories (`ROOM_FACTORIES`, same shape as hub.GAMES).

The hub's `RoomFactory` takes its `LiveSession`; `id`, `seed` and the session's stored `options`
(tempo, rounds, …; validated by `make_room` when the session is created) are read here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any, Protocol

from server.games.boccia import BocciaRoom, BocciaSettings, LiveBocciaRoom
from server.games.engine import GameConfigError, GameRoom
from server.games.live_room import LiveGameRoom
from server.games.rhythm import RhythmRoom, RhythmSettings
from server.games.whack_a_mole import MoleSettings, WhackAMoleRoom

ROOMS: dict[str, tuple[type[GameRoom], type]] = {
    "rhythm": (RhythmRoom, RhythmSettings),
    "whack_a_mole": (WhackAMoleRoom, MoleSettings),
    "boccia": (BocciaRoom, BocciaSettings),
}
ADAPTERS: dict[str, type[LiveGameRoom]] = {"boccia": LiveBocciaRoom}  # rooms with outcomes of their own


class _Session(Protocol):
    id: int
    seed: int
    options: dict | None


def make_room(game: str, session_id: int, seed: int = 0, options: Mapping[str, Any] | None = None) -> LiveGameRoom:
    """A live room for `game`; unknown game or option, or a value out of range: GameConfigError."""
    if game not in ROOMS:
        raise GameConfigError("game.error.unknown_game", f"{game!r}; known: {', '.join(ROOMS)}")
    room_cls, settings_cls = ROOMS[game]
    options = dict(options or {})
    known = {f.name for f in fields(settings_cls)}
    if set(options) - known:
        raise GameConfigError("game.error.unknown_option", f"{sorted(set(options) - known)}; known: {sorted(known)}")
    settings = settings_cls(**options)
    return ADAPTERS.get(game, LiveGameRoom)(room_cls(settings, seed=seed), session_id)


def _factory(game: str) -> Callable[[_Session], LiveGameRoom]:
    def make(live: _Session) -> LiveGameRoom:
        room = make_room(game, live.id, live.seed, getattr(live, "options", None))
        room.room.expected_players = len(getattr(live, "players", {}))
        return room

    return make


ROOM_FACTORIES: dict[str, Callable[[_Session], LiveGameRoom]] = {name: _factory(name) for name in ROOMS}
