"""The one adapter between a game room and the session hub's `Room` interface (server/realtime/room.py).

Everything the hub does not offer yet is bridged here and nowhere else:
- ticks: the hub has no tick call, so every hub call first runs the room's ticks up to `now`
  (`state` is called at the snapshot rate, which is the game's heartbeat);
- event kinds: the protocol's `EventKind` lists only the exercise room's kinds; game events of
  other kinds are kept in `game_state["events"]` (the last EVENT_WINDOW, numbered by `game_seq`)
  instead of the numbered room events, and flow as room events as soon as the protocol knows them;
- outcomes: game outcomes become `ExerciseOutcome`s (with round, reaction time and quality) and
  each `sync_result` a `SyncOutcome`;
- staff pause / resume and tempo: exposed as methods for the hub or REST layer to call.
"""

from __future__ import annotations

from collections import deque
from datetime import UTC, datetime, timedelta
from typing import Any, get_args

from server.games.engine import GameOutcome, GameRoom
from server.protocol.messages import EventKind, PlayerState
from server.protocol.records import ExerciseOutcome, SyncOutcome
from server.realtime.room import PlayerInfo, PoseInput, RoomOutput

HUB_EVENT_KINDS = frozenset(get_args(EventKind))
EVENT_WINDOW = 64


class LiveGameRoom:
    """A `Room` for the hub: delegates to a `GameRoom`, converts its outputs."""

    def __init__(self, room: GameRoom, session_id: int, epoch: datetime | None = None):
        self.room = room
        self.game = room.game
        self.session_id = session_id
        self.epoch = epoch or datetime.now(UTC)
        self._origin: float | None = None  # hub clock of the first call, to date outcomes
        self._game_seq = 0
        self._recent: deque[dict[str, Any]] = deque(maxlen=EVENT_WINDOW)
        self._out = RoomOutput()

    def _at(self, now: float) -> None:
        if self._origin is None:
            self._origin = now

    def on_join(self, player: PlayerInfo, now: float) -> None:
        self._at(now)
        self.room.on_join(player, now)

    def on_disconnect(self, slot: int, now: float) -> None:
        self.room.on_disconnect(slot, now)

    def on_reconnect(self, slot: int, now: float) -> None:
        self.room.on_reconnect(slot, now)

    def on_leave(self, slot: int, now: float) -> None:
        self.room.on_leave(slot, now)

    def on_pose(self, pose: PoseInput, now: float) -> None:
        self._at(now)
        self.room.on_pose(pose, now)

    def pause(self, now: float) -> None:
        self.room.pause(now)

    def resume(self, now: float) -> None:
        self.room.resume(now)

    def state(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]:
        players, game_state = self.room.snapshot(now)
        self._collect()
        game_state["events"] = list(self._recent)
        return players, game_state

    def drain(self) -> RoomOutput:
        self._collect()
        out, self._out = self._out, RoomOutput()
        return out

    def close(self, now: float) -> None:
        self.room.close(now)
        self._collect()

    def _collect(self) -> None:
        events, outcomes = self.room.drain()
        for ev in events:
            if ev.kind in HUB_EVENT_KINDS:
                self._out.events.append((ev.kind, ev.slot, ev.data))  # type: ignore[arg-type]
            else:
                if ev.kind == "sync_result":
                    self._out.outcomes.append(self._sync(ev.data))
                self._game_seq += 1
                self._recent.append({"game_seq": self._game_seq, "kind": ev.kind, "player": ev.slot,
                                     "data": ev.data})
        self._out.outcomes.extend(self._outcome(o) for o in outcomes)

    def _outcome(self, o: GameOutcome) -> ExerciseOutcome:
        origin = self._origin or 0.0
        return ExerciseOutcome(
            session_id=self.session_id, participant_id=o.participant_id, template=o.template,
            dtw_score=o.dtw_score, pose_accuracy=o.pose_accuracy, duration_s=o.duration_s,
            frames=o.frames, started_at=self.epoch + timedelta(seconds=o.started_at - origin),
            ended_at=self.epoch + timedelta(seconds=o.ended_at - origin),
            round=o.round, reaction_time_s=o.reaction_time_s, quality=o.quality,
            range_of_motion=o.range_of_motion)

    def _sync(self, data: dict[str, Any]) -> SyncOutcome:
        a, b = (self.room.seats[slot].info.participant_id for slot in data["players"])
        lock_a, lock_b = data["beat_locking"]
        return SyncOutcome(session_id=self.session_id, participant_a=a, participant_b=b, round=data["round"],
                           correlation=data["correlation"], lag_s=data["lag_s"], angle_dtw=data["angle_dtw"],
                           beat_locking_a=lock_a, beat_locking_b=lock_b)
