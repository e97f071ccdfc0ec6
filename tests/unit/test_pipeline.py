"""The per-person pipeline: calibrate, track, classify, score; bad input never raises."""

import numpy as np
import pytest

from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.synthetic import Camera, render, tpose_lead_in
from server.estimation.templates import load_template

FAST = SSGAConfig(agents=100, iterations=300)
CAM = Camera()


def stream(pose="arms_side", noise=1.0, seed=0, drop=0.0):
    tpl = load_template(pose).angles
    angles = np.concatenate([tpose_lead_in(tpl[0]), tpl])
    return render(angles, [CAM], noise_px=noise, drop_rate=drop, seed=seed).keypoints[0], angles


def feed(pipe, kps, fps=30.0):
    return [pipe.push(k, i / fps) for i, k in enumerate(kps)]


def test_tracks_from_the_start_calibrates_on_the_tpose_and_recognises_the_pose():
    kps, truth = stream("arms_up")
    pipe = PersonPipeline(PipelineConfig(ssga=FAST, intrinsics=(CAM.fx, CAM.fy, CAM.cx, CAM.cy)), seed=1)
    events = feed(pipe, kps)
    # no T-pose gate (issue 15): tracking with lengths from the stream until the T-pose is measured
    assert events[0].status == "tracking" and events[0].body_source == "stream"
    assert events[-1].body_source == "tpose"
    assert events[0].keypoints.shape == (17, 3)  # the 2D skeleton as used, for live displays
    tracking = [e for e in events if e.status == "tracking"]
    assert len(tracking) > 0.6 * len(events)
    held = events[len(events) - 45]  # inside the 1 s hold of the template
    assert held.pose == "arms_up" and held.pose_confidence > 0.9
    assert np.degrees(np.abs(held.angles - truth[len(events) - 45])[:, 1:]).max() < 12
    assert held.joints3d.shape == (2, 3, 3)
    assert pipe.score("arms_up") < pipe.score("arms_forward")


def test_same_seed_same_events():
    kps, _ = stream()
    a = [e.angles for e in feed(PersonPipeline(PipelineConfig(ssga=FAST), seed=3), kps) if e.angles is not None]
    b = [e.angles for e in feed(PersonPipeline(PipelineConfig(ssga=FAST), seed=3), kps) if e.angles is not None]
    np.testing.assert_array_equal(np.array(a), np.array(b))


def calibrated_pipeline():
    kps, _ = stream()
    pipe = PersonPipeline(PipelineConfig(ssga=FAST), seed=0)
    feed(pipe, kps[:40])
    assert pipe.calibration is not None
    return pipe, kps


def test_nan_and_infinite_coordinates_are_masked():
    pipe, kps = calibrated_pipeline()
    k = kps[40].copy()
    k[7, 0] = np.nan
    k[9, 1] = np.inf
    k[8] = [np.nan, np.nan, np.nan]
    e = pipe.push(k, 40 / 30)
    assert e.status == "tracking" and np.isfinite(e.angles).all()


@pytest.mark.parametrize(
    ("keypoints", "problem"),
    [(np.zeros((16, 3)), "wrong_keypoint_count"), (np.zeros((17, 2)), "wrong_keypoint_count"),
     (np.zeros((0,)), "wrong_keypoint_count")],
)  # fmt: skip
def test_wrong_shapes_are_bad_input(keypoints, problem):
    pipe, _ = calibrated_pipeline()
    e = pipe.push(keypoints, 99.0)
    assert e.status == "bad_input" and e.problem == problem


def test_a_person_without_shoulders_is_no_person():
    pipe, kps = calibrated_pipeline()
    k = kps[40].copy()
    k[[5, 6], 2] = 0.0
    e = pipe.push(k, 40 / 30)
    assert e.status == "no_person" and e.problem == "no_shoulders"
    assert pipe.push(kps[41], 41 / 30).status == "tracking"  # and the stream goes on


def test_one_missing_shoulder_is_filled_from_the_other():
    pipe, kps = calibrated_pipeline()
    k = kps[40].copy()
    k[6, 2] = 0.0
    e = pipe.push(k, 40 / 30)
    assert e.status == "tracking"


def test_frames_out_of_order_or_without_time_are_skipped():
    pipe, kps = calibrated_pipeline()
    assert pipe.push(kps[40], 40 / 30).status == "tracking"
    e = pipe.push(kps[41], 39 / 30)
    assert e.status == "bad_input" and e.problem == "out_of_order"
    assert pipe.push(kps[41], float("nan")).problem == "bad_timestamp"
    assert pipe.push(kps[41], 41 / 30).status == "tracking"


def test_calibration_problems_do_not_raise():
    kps, _ = stream()
    pipe = PersonPipeline(PipelineConfig(ssga=FAST), seed=0)
    with pytest.raises(ValueError, match="nothing estimated"):
        pipe.score("arms_up")
    k = kps[0].copy()
    k[7, :2] = k[5, :2]
    e = pipe.push(k, 0.0)
    assert e.status == "tracking"  # the T-pose's problem no longer stops tracking (issue 15)


def test_dtw_guided_pipeline_runs_with_a_template():
    kps, _ = stream("pose2")
    pipe = PersonPipeline(PipelineConfig(ssga=FAST), seed=0, template="pose2")
    calibrating = feed(pipe, kps[:60])  # the 2 s T-pose at the full rate, then every third frame
    events = [pipe.push(k, (60 + 3 * i) / 30) for i, k in enumerate(kps[60::3])]
    assert calibrating[-1].status == "tracking"
    assert all(e.status == "tracking" for e in events)
    assert pipe.aligned_index > 0
