"""Game names → room classes, and the hub's room factories (`ROOM_FACTORIES`: one per game,
the plain "exercise" room included).

A factory takes the hub's live session; its `id`, `seed`, `template` and stored `options` (tempo,
rounds, …; validated by `make_room` when the session is created) are read here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any, Protocol

from server.estimation.templates import load_template
from server.games.boccia import BocciaRoom, BocciaSettings
from server.games.engine import GameConfigError, GameRoom
from server.games.exercise import ExerciseRoom
from server.games.rhythm import RhythmRoom, RhythmSettings
from server.games.room import Room
from server.games.whack_a_mole import MoleSettings, WhackAMoleRoom

ROOMS: dict[str, tuple[Callable[..., GameRoom], type]] = {  # room class (settings, seed=...), settings class
    "rhythm": (RhythmRoom, RhythmSettings),
    "whack_a_mole": (WhackAMoleRoom, MoleSettings),
    "boccia": (BocciaRoom, BocciaSettings),
}


class _Session(Protocol):
    id: int
    seed: int
    options: dict | None
    template: str | None


def make_room(game: str, session_id: int, seed: int = 0, options: Mapping[str, Any] | None = None) -> GameRoom:
    """A live room for `game`; unknown game or option, or a value out of range: GameConfigError."""
    if game not in ROOMS:
        raise GameConfigError("game.error.unknown_game", f"{game!r}; known: {', '.join(ROOMS)}")
    room_cls, settings_cls = ROOMS[game]
    options = dict(options or {})
    known = {f.name for f in fields(settings_cls)}
    if set(options) - known:
        raise GameConfigError("game.error.unknown_option", f"{sorted(set(options) - known)}; known: {sorted(known)}")
    settings = settings_cls(**options)
    room = room_cls(settings, seed=seed)
    room.session_id = session_id
    return room


def _factory(game: str) -> Callable[[_Session], Room]:
    def make(live: _Session) -> Room:
        room = make_room(game, live.id, live.seed, getattr(live, "options", None))
        room.expected_players = len(getattr(live, "players", {}))
        return room

    return make


def _exercise_room(live: _Session) -> Room:
    if live.template is None:
        raise ValueError("an exercise session needs a template")
    return ExerciseRoom(live.id, load_template(live.template))


ROOM_FACTORIES: dict[str, Callable[[_Session], Room]] = {
    "exercise": _exercise_room,
    **{name: _factory(name) for name in ROOMS},
}
