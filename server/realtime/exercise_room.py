"""The plain "exercise" room: every player follows one template, over and over; each finished
repetition is scored and reported at once (so a crash loses at most the repetition in progress).

A repetition starts with the first tracked frame (tracking needs no T-pose: docs/estimation.md),
or after the previous repetition, and ends when it has lasted the template's duration (capture
clock), or when the player leaves, drops out past the grace period, or the session ends. Its score is the DTW
distance between the estimated angle trajectory and the template (lower is better); pose accuracy
is the share of its frames whose classified pose equals the template's pose at the same moment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

import numpy as np

from server.db.models import utcnow
from server.db.results import ExerciseOutcome
from server.estimation.dtw import dtw
from server.estimation.poses import classify
from server.estimation.range_of_motion import range_of_motion
from server.estimation.templates import Template
from server.protocol.messages import FrameRef, PlayerState, Skeleton, skeleton
from server.realtime.room import PlayerInfo, PoseInput, RoomOutput


def _angles(values: np.ndarray | None) -> list[list[float | None]] | None:
    if values is None:
        return None
    return [[float(v) if math.isfinite(v) else None for v in side] for side in np.asarray(values)]


@dataclass
class _Player:
    info: PlayerInfo
    connected: bool = True
    status: str = "waiting"
    calibrated: bool = False
    calibration_progress: float = 0.0
    pose: str | None = None
    pose_confidence: float = 0.0
    angles: list[list[float | None]] | None = None
    keypoints: Skeleton | None = None
    last_frame: FrameRef | None = None
    score: float | None = None
    exercises_done: int = 0
    # the exercise in progress
    started_at: datetime | None = None
    t_first: float | None = None
    t_last: float | None = None
    trajectory: list[np.ndarray] = field(default_factory=list)
    pose_hits: int = 0


class ExerciseRoom:
    game = "exercise"

    def __init__(self, session_id: int, template: Template):
        self.session_id = session_id
        self.template = template
        self._expected = [classify(a)[0] for a in template.angles]
        self._players: dict[int, _Player] = {}
        self._out = RoomOutput()

    def _emit(self, kind: str, slot: int | None, **data: Any) -> None:
        self._out.events.append((kind, slot, data))  # type: ignore[arg-type]

    def on_join(self, player: PlayerInfo, now: float) -> None:
        self._players[player.slot] = _Player(player)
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
        self._finish(player)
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
        if player.started_at is None:
            player.started_at = utcnow()
            player.t_first = pose.frame.t
            self._emit("exercise_started", pose.slot, template=self.template.name,
                       frame=pose.frame.frame)
        assert player.t_first is not None
        player.t_last = pose.frame.t
        player.trajectory.append(np.asarray(pose.event.angles, dtype=float))
        index = min(int((pose.frame.t - player.t_first) * self.template.fps),
                    len(self._expected) - 1)
        player.pose_hits += pose.event.pose == self._expected[index]
        if pose.frame.t - player.t_first >= self.template.duration:
            self._finish(player)

    def _finish(self, player: _Player) -> None:
        if player.started_at is None or not player.trajectory:
            return
        frames = len(player.trajectory)
        score = dtw(np.array(player.trajectory), self.template.angles)
        accuracy = player.pose_hits / frames
        duration = float((player.t_last or 0.0) - (player.t_first or 0.0))
        player.score = score
        player.exercises_done += 1
        self._out.outcomes.append(ExerciseOutcome(
            session_id=self.session_id, participant_id=player.info.participant_id,
            template=self.template.name, dtw_score=score, pose_accuracy=accuracy,
            duration_s=duration, frames=frames, started_at=player.started_at,
            ended_at=utcnow(), range_of_motion=range_of_motion(player.trajectory)))
        self._emit("exercise_result", player.info.slot, template=self.template.name,
                   dtw_score=score, pose_accuracy=accuracy, frames=frames, duration_s=duration)
        player.started_at = player.t_first = player.t_last = None
        player.trajectory = []
        player.pose_hits = 0

    def state(self, now: float) -> tuple[list[PlayerState], dict[str, Any]]:
        players = [
            PlayerState(slot=p.info.slot, participant=p.info.name, connected=p.connected,
                        status=p.status, calibration_progress=p.calibration_progress,
                        pose=p.pose, pose_confidence=p.pose_confidence, angles=p.angles,
                        score=p.score, exercises_done=p.exercises_done, last_frame=p.last_frame,
                        keypoints=p.keypoints)
            for p in sorted(self._players.values(), key=lambda p: p.info.slot)
        ]
        return players, {"template": self.template.name}

    def drain(self) -> RoomOutput:
        out, self._out = self._out, RoomOutput()
        return out

    def close(self, now: float) -> None:
        for slot in list(self._players):
            self.on_leave(slot, now)
