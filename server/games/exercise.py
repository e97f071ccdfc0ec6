"""The plain "exercise" room: every player follows one template, over and over; each finished
repetition is scored and reported at once (so a crash loses at most the repetition in progress).

Tracking needs no T-pose (docs/estimation.md). A repetition is one performance of the template's
movement, segmented from the tracked angle stream by `estimation.repetitions.RepetitionCounter`:
standing still counts none, however long, and a movement left unfinished when the player leaves or
the session ends is not one. Each is scored by its movement match (0-100, stored as `quality` =
match / 100), the thesis's DTW distance against the template (lower is better; for researchers)
and its range of motion; pose accuracy is the share of its frames classified as the template's
pose at the moment DTW aligns them with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import timedelta
from typing import Any

import numpy as np

from server.estimation.poses import classify
from server.estimation.repetitions import Repetition, RepetitionCounter, core_model
from server.estimation.templates import Template
from server.games.room import Event, PlayerInfo, PoseInput, Room, RoomOutput
from server.protocol.events import event_data
from server.protocol.game_state import ExerciseState
from server.protocol.messages import FrameRef, PlayerState, PlayerStatus, Skeleton, skeleton
from server.protocol.records import ExerciseOutcome, utcnow


def _angles(values: np.ndarray | None) -> list[list[float | None]] | None:
    if values is None:
        return None
    return [[float(v) if math.isfinite(v) else None for v in side] for side in np.asarray(values)]


@dataclass
class _Player:
    info: PlayerInfo
    connected: bool = True
    status: PlayerStatus = "waiting"
    calibrated: bool = False
    calibration_progress: float = 0.0
    pose: str | None = None
    pose_confidence: float = 0.0
    angles: list[list[float | None]] | None = None
    keypoints: Skeleton | None = None
    last_frame: FrameRef | None = None
    score: float | None = None  # the last repetition's movement match, 0..100
    exercises_done: int = 0  # repetitions counted
    counter: RepetitionCounter | None = None
    moving: bool = False  # a repetition is in progress


class ExerciseRoom(Room):
    game = "exercise"

    def __init__(self, session_id: int, template: Template):
        self.session_id = session_id
        self.template = template
        self._expected = [classify(a)[0] for a in core_model(template.name).angles]  # what a repetition spans
        self._players: dict[int, _Player] = {}
        self._out = RoomOutput()

    def _emit(self, kind: str, slot: int | None, **data: Any) -> None:
        self._out.events.append(Event(kind, slot, event_data(kind, data)))  # type: ignore[arg-type]

    def on_join(self, player: PlayerInfo, now: float) -> None:
        self._players[player.slot] = _Player(player, counter=RepetitionCounter(self.template))
        self._emit("player_joined", player.slot, participant=player.name)

    def on_disconnect(self, slot: int, now: float) -> None:
        self._players[slot].connected = False

    def on_reconnect(self, slot: int, now: float) -> None:
        self._players[slot].connected = True
        self._emit("player_reconnected", slot)

    def on_leave(self, slot: int, now: float) -> None:
        player = self._players.get(slot)
        if player is None or player.status == "left":
            return
        player.status, player.connected = "left", False
        self._emit("player_left", slot)

    def on_pose(self, pose: PoseInput, now: float) -> None:
        player = self._players[pose.slot]
        if player.status == "left":
            return
        ev = pose.event
        player.status = ev.status
        player.calibration_progress = float(ev.calibration_progress)
        player.angles = _angles(ev.angles)
        player.keypoints = skeleton(getattr(ev, "keypoints", None))
        player.last_frame = pose.frame
        player.pose_confidence = float(ev.pose_confidence)
        if ev.status == "calibrating":
            player.calibrated = False
        elif ev.status == "tracking" and not player.calibrated:
            player.calibrated = True
            self._emit("calibrated", pose.slot, frame=pose.frame.frame)
        if ev.status == "tracking" and ev.angles is not None:
            self._track(player, pose)
        if ev.pose != player.pose and ev.pose is not None:
            self._emit("pose_changed", pose.slot, pose=ev.pose, frame=pose.frame.frame)
        player.pose = ev.pose

    def _track(self, player: _Player, pose: PoseInput) -> None:
        assert player.counter is not None
        rep = player.counter.push(pose.frame.t, pose.event.angles)
        if player.counter.in_progress and not player.moving:
            self._emit("exercise_started", pose.slot, template=self.template.name, frame=pose.frame.frame)
        player.moving = player.counter.in_progress
        if rep is not None:
            self._finish(player, rep)

    def _finish(self, player: _Player, rep: Repetition) -> None:
        frames = len(rep.angles)
        poses = [classify(a)[0] for a in rep.angles]
        accuracy = sum(p == self._expected[j] for p, j in zip(poses, rep.match.aligned, strict=True)) / frames
        match = round(rep.match.score, 1)
        ended = utcnow()
        player.score = match
        player.exercises_done += 1
        self._out.outcomes.append(
            ExerciseOutcome(
                session_id=self.session_id,
                participant_id=player.info.participant_id,
                template=self.template.name,
                dtw_score=rep.dtw_score,
                pose_accuracy=accuracy,
                duration_s=rep.duration_s,
                frames=frames,
                started_at=ended - timedelta(seconds=rep.duration_s),
                ended_at=ended,
                quality=match / 100.0,
                range_of_motion=rep.range_of_motion,
            )
        )
        self._emit(
            "exercise_result",
            player.info.slot,
            template=self.template.name,
            match=match,
            quality=match / 100.0,
            dtw_score=rep.dtw_score,
            pose_accuracy=accuracy,
            frames=frames,
            duration_s=rep.duration_s,
        )

    def state(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]:
        players = [
            PlayerState(
                slot=p.info.slot,
                participant=p.info.name,
                connected=p.connected,
                status=p.status,
                calibration_progress=p.calibration_progress,
                pose=p.pose,
                pose_confidence=p.pose_confidence,
                angles=p.angles,
                score=p.score,
                exercises_done=p.exercises_done,
                last_frame=p.last_frame,
                keypoints=p.keypoints,
            )
            for p in sorted(self._players.values(), key=lambda p: p.info.slot)
        ]
        return players, ExerciseState(template=self.template.name).model_dump()

    def drain(self) -> RoomOutput:
        out, self._out = self._out, RoomOutput()
        return out

    def dispose(self, now: float) -> None:
        for slot in list(self._players):
            self.on_leave(slot, now)
