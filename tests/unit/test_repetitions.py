"""Repetition counting and the movement match (server/estimation/repetitions.py) on generated
streams whose truth is known: still, a replay, half the range, too fast, too slow; then the same
through the real estimation pipeline (rendered keypoints with noise, SSGA)."""

import numpy as np
import pytest

from server.estimation import synthetic
from server.estimation.pipeline import REALTIME_SSGA, PersonPipeline, PipelineConfig
from server.estimation.repetitions import (
    RepetitionCounter,
    core_model,
    movement_match,
)
from server.estimation.templates import load_template

FPS = 30.0
ALL = ("arms_forward", "arms_side", "arms_up", "left_up", "right_up", "pose1", "pose2", "pose3")


def at_speed(angles: np.ndarray, duration_factor: float) -> np.ndarray:
    """The movement done in `duration_factor` times the template's time (0.5: twice as fast)."""
    n = max(2, int(round(len(angles) * duration_factor)))
    x = np.linspace(0, len(angles) - 1, n)
    i = np.floor(x).astype(int)
    u = (x - i)[:, None, None]
    return angles[i] * (1 - u) + angles[np.minimum(i + 1, len(angles) - 1)] * u


def session(name: str, movement: np.ndarray, times: int, rest_s: float = 0.5) -> np.ndarray:
    """T-pose (calibration), into the start posture, then the movement `times` with rests between."""
    start = load_template(name).angles[:1]
    rest = np.repeat(start, int(rest_s * FPS), axis=0)
    return np.concatenate([synthetic.tpose_lead_in(start[0])] + [movement, rest] * times + [rest])


def count(name: str, angles: np.ndarray) -> list:
    counter = RepetitionCounter(load_template(name))
    return [r for i, a in enumerate(angles) if (r := counter.push(i / FPS, a)) is not None]


@pytest.mark.parametrize("name", ALL)
def test_still_counts_nothing_and_replay_speeds_and_half_range_count_the_truth(name: str) -> None:
    """Issue 18 on every template: still 0; a replay, twice as fast, twice as slow and at half the
    range within one of the 3 done (here, on the angles themselves, exactly 3)."""
    tpl = load_template(name)
    assert count(name, session(name, np.repeat(tpl.angles[:1], int(20 * FPS), axis=0), 1)) == []
    for label, movement in (
        ("replay", tpl.angles),
        ("fast", at_speed(tpl.angles, 0.5)),
        ("slow", at_speed(tpl.angles, 2.0)),
        ("half", synthetic.scaled_motion(tpl.angles, 0.5)),
    ):
        reps = count(name, session(name, movement, 3))
        assert len(reps) == 3, (name, label, len(reps))
        if label != "half":
            assert all(r.match.score >= 90 for r in reps), (label, [r.match.score for r in reps])


def test_a_replay_matches_100_and_a_still_person_0() -> None:
    for name in ALL:
        core = core_model(name)
        assert movement_match(core.angles, core).score == pytest.approx(100.0)
        assert movement_match(np.repeat(core.angles[:1], 90, axis=0), core).score == pytest.approx(0.0, abs=1e-6)


SIDE = {"left": 0, "right": 1}
COLUMN = {"theta2": 1, "theta3": 2, "theta4": 3}


def reach_of(rep, start: np.ndarray, side: str, angle: str) -> float:
    """How far (degrees) the angle's range of motion reaches from the start posture."""
    origin = np.degrees(start[SIDE[side], COLUMN[angle]])
    return max(abs(bound - origin) for bound in rep.range_of_motion[side][angle])


@pytest.mark.parametrize("name", ALL)
def test_half_the_range_counts_with_a_lower_match_and_half_the_range_of_motion(name: str) -> None:
    tpl = load_template(name)
    full = count(name, session(name, tpl.angles, 2))
    half = count(name, session(name, synthetic.scaled_motion(tpl.angles, 0.5), 4))
    assert len(half) == 4
    assert all(h.match.score < min(r.match.score for r in full) for h in half), [h.match.score for h in half]
    # every angle the template moves reaches half as far from the start posture (pose1 turns only
    # theta1, which the range of motion leaves out: server/estimation/range_of_motion.py)
    start = tpl.angles[0]
    moved = [(s, a) for s in SIDE for a in COLUMN if reach_of(full[0], start, s, a) > 10.0]
    assert moved or name == "pose1"
    for rep in half:
        for side, angle in moved:
            assert reach_of(rep, start, side, angle) == pytest.approx(
                0.5 * reach_of(full[0], start, side, angle), rel=0.05
            ), (side, angle)


@pytest.mark.parametrize("name", ALL)
def test_jitter_and_a_slow_drift_of_posture_count_nothing(name: str) -> None:
    """A person standing in the start posture: 5 degrees of jitter on every angle (white, each frame),
    then a slow drift of 10 degrees forward and out to the sides over 20 s and back."""
    start = load_template(name).angles[0]
    rng = np.random.default_rng(3)
    jitter = start + rng.normal(0.0, np.radians(5.0), (int(30 * FPS), 2, 4))
    drift = np.sin(np.linspace(0.0, np.pi, int(40 * FPS)))[:, None, None] * np.radians(10.0)
    drifted = np.repeat(start[None], len(drift), axis=0)
    drifted[:, :, 1] += drift[:, :, 0]  # forward
    drifted[:, 0, 2] += drift[:, 0, 0]  # out to the sides (the right arm's theta3 is negative)
    drifted[:, 1, 2] -= drift[:, 0, 0]
    assert count(name, session(name, np.concatenate([jitter, drifted]), 1)) == []


def test_fidgeting_and_another_movement_count_nothing() -> None:
    side = load_template("arms_side").angles
    assert count("arms_side", session("arms_side", synthetic.scaled_motion(side, 0.15), 6)) == []
    counter = RepetitionCounter(load_template("arms_forward"))  # raising the arms sideways instead
    angles = session("arms_forward", side, 3)
    assert [counter.push(i / FPS, a) for i, a in enumerate(angles)] == [None] * len(angles)
    assert counter.rejected == 3


def test_counting_frames_with_lost_angles_skips_them() -> None:
    tpl = load_template("arms_side")
    angles = session("arms_side", tpl.angles, 3)
    angles[::7, 1] = np.nan  # one frame in seven without its right arm
    assert len(count("arms_side", angles)) == 3
    assert RepetitionCounter(tpl).push(0.0, np.zeros((3, 4))) is None  # a wrongly shaped frame


def estimated(name: str, angles: np.ndarray, seed: int = 1) -> list:
    """Count on what the real pipeline estimates from rendered, noisy keypoints."""
    cam = synthetic.Camera()
    rendered = synthetic.render(angles, [cam], noise_px=2.0, drop_rate=0.05, seed=seed)
    pipe = PersonPipeline(
        PipelineConfig(ssga=REALTIME_SSGA, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy)), seed=seed, template=name
    )
    counter = RepetitionCounter(load_template(name))
    reps = []
    for i in range(len(angles)):
        event = pipe.push(rendered.keypoints[0, i], i / FPS)
        if event.status == "tracking" and (rep := counter.push(i / FPS, event.angles)) is not None:
            reps.append(rep)
    return reps


def test_through_the_estimation_pipeline_counts_are_within_one_at_three_speeds_and_zero_when_still() -> None:
    """pose2: the thesis's forward swings, the direction one camera sees worst (arms_forward still too)."""
    for name in ("arms_forward", "pose2"):
        still = np.repeat(load_template(name).angles[:1], int(10 * FPS), axis=0)
        assert estimated(name, session(name, still, 1)) == []
    tpl = load_template("pose2")
    for factor in (0.5, 1.0, 2.0):
        reps = estimated("pose2", session("pose2", at_speed(tpl.angles, factor), 3))
        assert abs(len(reps) - 3) <= 1, (factor, len(reps))
        assert max(r.match.score for r in reps) >= 75, (factor, [r.match.score for r in reps])
