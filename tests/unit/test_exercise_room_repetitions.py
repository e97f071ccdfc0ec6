"""The plain exercise room counts repetitions of the movement, not time windows (issue 18, item 1):
a person standing still after the T-pose gets none; each stored result is one repetition with its
movement match (0-100) and range of motion."""

import numpy as np

from server.estimation.pipeline import PoseEvent
from server.estimation.poses import classify
from server.estimation.repetitions import core_model
from server.estimation.synthetic import scaled_motion, tpose_lead_in
from server.estimation.templates import load_template
from server.games.exercise import ExerciseRoom
from server.games.room import PlayerInfo, PoseInput
from server.protocol.messages import FrameRef

FPS = 30.0


def play(room: ExerciseRoom, angles: np.ndarray, calibrating_frames: int = 60) -> None:
    """The player's frames as the pipeline reports them: calibrating during the T-pose, then tracking."""
    room.on_join(PlayerInfo(0, 7, "Hana"), 0.0)
    for i, a in enumerate(angles):
        t = i / FPS
        if i < calibrating_frames:
            event = PoseEvent(t, "calibrating", i / calibrating_frames)
        else:
            pose, confidence, _ = classify(a)
            event = PoseEvent(t, "tracking", 1.0, angles=a, pose=pose, pose_confidence=confidence)
        room.on_pose(PoseInput(0, FrameRef(camera="front", frame=i, t=t), event), t)


def test_standing_still_after_the_t_pose_counts_nothing() -> None:
    tpl = load_template("arms_forward")
    still = np.repeat(tpl.angles[:1], int(33 * FPS), axis=0)  # 33 s of not moving (the report: 11 counted)
    room = ExerciseRoom(1, tpl)
    play(room, np.concatenate([tpose_lead_in(tpl.angles[0]), still]))
    players, _ = room.state(40.0)
    out = room.drain()
    assert players[0].exercises_done == 0
    assert out.outcomes == [] and not [e for e in out.events if e[0] == "exercise_result"]
    room.dispose(40.0)
    assert room.drain().outcomes == []  # leaving does not turn the stillness into a repetition


def test_each_repetition_of_a_replay_is_one_result_with_its_match() -> None:
    tpl = load_template("arms_forward")
    rest = np.repeat(tpl.angles[:1], 15, axis=0)
    angles = np.concatenate([tpose_lead_in(tpl.angles[0])] + [tpl.angles, rest] * 4)
    room = ExerciseRoom(1, tpl)
    play(room, angles)
    players, _ = room.state(60.0)
    out = room.drain()
    assert players[0].exercises_done == len(out.outcomes) == 4
    results = [e[2] for e in out.events if e[0] == "exercise_result"]
    assert len(results) == 4
    core = core_model("arms_forward")
    for outcome, result in zip(out.outcomes, results, strict=True):
        assert outcome.quality is not None and outcome.quality >= 0.9  # movement match / 100
        assert result["match"] >= 90 and result["dtw_score"] == outcome.dtw_score
        # the template's movement: leaving and coming back to its start posture (2.2 of its 3 s)
        assert 0.9 * core.duration <= outcome.duration_s <= 1.1 * core.duration
        assert outcome.range_of_motion["left"]["theta2"][1] > 70  # arms forward: up to 83 degrees
        assert outcome.pose_accuracy >= 0.8  # frames classified as the template's pose at the aligned moment


def test_half_the_range_counts_with_about_half_the_match() -> None:
    tpl = load_template("arms_side")
    rest = np.repeat(tpl.angles[:1], 15, axis=0)
    half = scaled_motion(tpl.angles, 0.5)
    room = ExerciseRoom(1, tpl)
    play(room, np.concatenate([tpose_lead_in(tpl.angles[0])] + [half, rest] * 3))
    out = room.drain()
    assert len(out.outcomes) == 3
    assert all(0.3 <= o.quality <= 0.6 for o in out.outcomes)
    assert all(o.range_of_motion["left"]["theta3"][1] < 50 for o in out.outcomes)  # half of 86 degrees
