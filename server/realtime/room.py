"""The room interface the session hub drives: inputs and a clock in, snapshots and events out.

A room never touches sockets or SQL. The hub calls the `on_*` methods as things happen, `drain`
right after each (to store finished exercises at once and number the events), and `state` at the
snapshot rate. The games issue implements its rooms against this same interface.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from server.db.results import ExerciseOutcome, SyncOutcome
from server.protocol.messages import EventKind, FrameRef, PlayerState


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


@dataclass
class RoomOutput:
    """What happened since the last drain: events to number and fan out, outcomes to store."""

    events: list[tuple[EventKind, int | None, dict[str, Any]]] = field(default_factory=list)
    outcomes: list[ExerciseOutcome | SyncOutcome] = field(default_factory=list)


class Room(Protocol):
    game: str

    def on_join(self, player: PlayerInfo, now: float) -> None: ...
    def on_disconnect(self, slot: int, now: float) -> None: ...
    def on_reconnect(self, slot: int, now: float) -> None: ...
    def on_leave(self, slot: int, now: float) -> None: ...
    def on_pose(self, pose: PoseInput, now: float) -> None: ...
    def state(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]: ...
    def drain(self) -> RoomOutput: ...
    def close(self, now: float) -> None: ...
