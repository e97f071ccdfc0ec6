"""The one room model every game implements: lifecycle in, typed events and outcomes out.

A room never touches sockets or SQL. The session hub (server/realtime/) drives it:

    create      the registry makes the room for a session (`server.games.registry.make_room`)
    on_join     a player's first camera joined          on_leave      the player left for good
    on_disconnect / on_reconnect   the player's cameras dropped / came back (grace period)
    on_pose     one pipeline result of the player's primary camera
    tick(now)   the hub's fixed-rate clock (`tick_hz`): the room's time goes on without input
    state(now)  what the displays show (read only; the hub calls it at the snapshot rate)
    drain()     the events and outcomes since the last drain (the hub numbers every event, in one
                stream per session, and hands the outcomes to the session's writer)
    dispose     the session ends: what is in progress is scored, everyone leaves

Events are `Event(kind, slot, data)` of the kinds `server.protocol.messages.EventKind` lists
(a new game adds its kinds there), each `data` checked against its kind's model
(`server.protocol.events.event_data`); a room's state is checked against its game's model
(`server.protocol.game_state`). Outcomes are the `Outcome` union of server.db.results: a game
with results of its own (boccia's throws and ends) adds its record type to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

from server.protocol.messages import EventKind, FrameRef, PlayerState
from server.protocol.records import Outcome


@dataclass(frozen=True)
class PlayerInfo:
    slot: int
    participant_id: int
    name: str


@dataclass(frozen=True)
class PoseInput:
    """One pipeline result for a player's primary camera, with the frame it came from."""

    slot: int
    frame: FrameRef
    event: Any  # server.estimation.pipeline.PoseEvent


class Event(NamedTuple):
    """Something that happened in a room; the hub numbers it (`RoomEvent.seq`) for the displays."""

    kind: EventKind
    slot: int | None
    data: dict[str, Any]


@dataclass
class RoomOutput:
    """What happened since the last drain: events to number and fan out, outcomes to store."""

    events: list[Event] = field(default_factory=list)
    outcomes: list[Outcome] = field(default_factory=list)


class Room:
    """The lifecycle the hub drives; a room overrides what it needs (see the module docstring)."""

    game = "room"
    tick_hz = 30.0

    def on_join(self, player: PlayerInfo, now: float) -> None:
        raise NotImplementedError

    def on_leave(self, slot: int, now: float) -> None:
        raise NotImplementedError

    def on_disconnect(self, slot: int, now: float) -> None:
        """The player's last camera dropped; they may come back within the grace period."""

    def on_reconnect(self, slot: int, now: float) -> None:
        """A camera of a disconnected player is back."""

    def on_pose(self, pose: PoseInput, now: float) -> None:
        raise NotImplementedError

    def tick(self, now: float) -> None:
        """The hub's clock: called `tick_hz` times a second whether or not input arrives."""

    def state(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]:
        raise NotImplementedError

    def drain(self) -> RoomOutput:
        raise NotImplementedError

    def dispose(self, now: float) -> None:
        raise NotImplementedError
