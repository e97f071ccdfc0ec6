"""Repetition counting and the movement match (server/estimation/repetitions.py) on generated
streams whose truth is known: still, a replay, half the range, too fast, too slow; then the same
through the real estimation pipeline (rendered keypoints with noise, SSGA)."""

import numpy as np
import pytest

from server.estimation import synthetic
from server.estimation.pipeline import REALTIME_SSGA, PersonPipeline, PipelineConfig
from server.estimation.repetitions import (
    REACH,
    RepetitionCounter,
    core_model,
    features,
    movement_match,
    template_model,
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
def test_still_counts_nothing_and_speeds_count_the_truth(name: str) -> None:
    tpl = load_template(name)
    assert count(name, session(name, np.repeat(tpl.angles[:1], int(20 * FPS), axis=0), 1)) == []
    for factor in (0.5, 1.0, 2.0):  # too fast, the template's pace, too slow
        reps = count(name, session(name, at_speed(tpl.angles, factor), 3))
        assert len(reps) == 3, (name, factor)
        assert all(r.match.score >= 90 for r in reps), (factor, [r.match.score for r in reps])


def test_a_replay_matches_100_and_a_still_person_0() -> None:
    for name in ALL:
        core = core_model(name)
        assert movement_match(core.angles, core).score == pytest.approx(100.0)
        assert movement_match(np.repeat(core.angles[:1], 90, axis=0), core).score == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("name", ["arms_side", "arms_up", "left_up", "pose1", "pose3"])
def test_half_the_range_counts_with_a_lower_match(name: str) -> None:
    reps = count(name, session(name, synthetic.scaled_motion(load_template(name).angles, 0.5), 4))
    assert len(reps) == 4
    assert all(35 <= r.match.score <= 75 for r in reps), [r.match.score for r in reps]


def test_fidgeting_and_another_movement_count_nothing() -> None:
    side = load_template("arms_side").angles
    assert count("arms_side", session("arms_side", synthetic.scaled_motion(side, 0.15), 6)) == []
    counter = RepetitionCounter(load_template("arms_forward"))  # raising the arms sideways instead
    angles = session("arms_forward", side, 3)
    assert [counter.push(i / FPS, a) for i, a in enumerate(angles)] == [None] * len(angles)
    assert counter.rejected == 3


def test_a_forward_swing_of_half_the_range_is_below_what_one_camera_tells_from_stillness() -> None:
    """Half of arms_forward's 83 degrees foreshortens the arm in the image by only a quarter; the
    progress stays under REACH, so it is not counted (a documented limit, not a wish)."""
    half = synthetic.scaled_motion(load_template("arms_forward").angles, 0.5)
    assert template_model("arms_forward").progress(features(half)).max() < REACH
    assert count("arms_forward", session("arms_forward", half, 3)) == []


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
    pipe = PersonPipeline(PipelineConfig(ssga=REALTIME_SSGA, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy)),
                          seed=seed, template=name)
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
