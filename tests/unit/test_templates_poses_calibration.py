"""Templates, pose classification and the T-pose calibration."""

import numpy as np
import pytest

from server.estimation.calibration import CalibrationError, TPoseCalibrator, robust_calibration, tpose_measurements
from server.estimation.keypoints import Keypoints2D
from server.estimation.kinematics import ARM_RANGES_BY_SIDE, T_POSE
from server.estimation.poses import POSE_NAMES, REST_ANGLES, classify, pose_distances
from server.estimation.synthetic import Body, Camera, render
from server.estimation.templates import (
    CALISTHENICS_POSES,
    THESIS_POSES,
    expand_keyframes,
    list_templates,
    load_template,
)


def test_every_template_loads_within_the_joint_ranges():
    assert set(THESIS_POSES + CALISTHENICS_POSES) <= set(list_templates())
    for name in list_templates():
        tpl = load_template(name)
        assert tpl.angles.ndim == 3 and tpl.angles.shape[1:] == (2, 4) and len(tpl.angles) > 30
        lo, hi = ARM_RANGES_BY_SIDE[..., 0], ARM_RANGES_BY_SIDE[..., 1]
        assert ((tpl.angles >= lo - 1e-9) & (tpl.angles <= hi + 1e-9)).all(), name
        assert tpl.title["en"] and tpl.title["ja"]
    with pytest.raises(KeyError, match="unknown template"):
        load_template("jumping_jacks")


def test_keyframes_expand_smoothly_and_reject_bad_times():
    keys = np.stack([np.zeros((2, 4)), np.ones((2, 4))])
    traj = expand_keyframes([0.0, 1.0], keys, fps=10)
    assert len(traj) == 11 and traj[0].max() == 0 and traj[-1].min() == pytest.approx(1)
    assert (np.diff(traj[:, 0, 0]) >= 0).all()
    with pytest.raises(ValueError, match="increase"):
        expand_keyframes([0.0, 0.0], keys, fps=10)


def test_the_five_poses_are_clearly_distinct_and_classified():
    held = {n: load_template(n).held for n in CALISTHENICS_POSES}
    for name, angles in held.items():
        pose, conf, prob = classify(angles)
        assert pose == name and conf > 0.97 and prob.sum() == pytest.approx(1)
        others = [d for n, d in zip(POSE_NAMES, pose_distances(angles), strict=True) if n != name]
        assert min(others) > 0.35  # radians of mean limb-direction difference
    assert classify(REST_ANGLES)[0] == "rest"


def test_classification_ignores_the_invisible_upper_arm_rotation():
    angles = load_template("arms_side").held.copy()
    angles[:, 0] = [1.2, -0.9]  # theta1 of a straight arm cannot be seen
    assert classify(angles)[0] == "arms_side"


def tpose_keypoints(frames=40, seed=0, noise=1.0):
    return render(np.repeat(T_POSE[None], frames, axis=0), [Camera()], noise_px=noise, seed=seed).keypoints[0]


def test_calibration_measures_the_body_in_pixels():
    body, cam = Body(), Camera()
    cal = TPoseCalibrator(frames_needed=30)
    result = None
    for k in tpose_keypoints():
        result = cal.push(Keypoints2D.from_triples(k)) or result
    assert result is not None and cal.progress == 1.0
    px_per_m = cam.fx / 2.0  # the person stands 2 m away
    assert result.upper_arm == pytest.approx([body.upper_arm * px_per_m] * 2, rel=0.03)
    assert result.forearm == pytest.approx([body.forearm * px_per_m] * 2, rel=0.03)
    assert result.shoulder_width == pytest.approx(body.shoulder_width * px_per_m, rel=0.03)


def test_calibration_completes_with_dropped_joints():
    kps = render(np.repeat(T_POSE[None], 60, axis=0), [Camera()], noise_px=2.0, drop_rate=0.1, seed=5).keypoints[0]
    cal = TPoseCalibrator(frames_needed=30)
    results = [cal.push(Keypoints2D.from_triples(k)) for k in kps]
    assert any(r is not None for r in results), "2 s of T-pose with 10 % dropped joints must calibrate"


def test_calibration_is_robust_to_a_few_bad_frames():
    good = np.array([[106.0, 106.0, 88.0, 88.0, 134.0]] * 40)
    good += np.random.default_rng(0).normal(0, 0.5, good.shape)
    bad = good.copy()
    bad[::8] *= [1.6, 0.5, 1.4, 0.6, 1.3]  # every eighth frame is a detector glitch
    clean, robust = robust_calibration(good), robust_calibration(bad)
    assert robust.upper_arm == pytest.approx(clean.upper_arm, rel=0.01)
    assert robust.shoulder_width == pytest.approx(clean.shoulder_width, rel=0.01)


def test_frames_that_are_no_t_pose_do_not_count():
    arms_down = render(np.repeat(REST_ANGLES[None], 5, axis=0), [Camera()]).keypoints[0]
    sample, problem = tpose_measurements(Keypoints2D.from_triples(arms_down[0]))
    assert problem == "not_a_tpose" and np.isnan(sample).all()
    bent = render(load_template("pose3").angles[18:19], [Camera()]).keypoints[0]  # elbows bent most
    assert tpose_measurements(Keypoints2D.from_triples(bent[0]))[1] == "arms_not_straight"
    k = tpose_keypoints(1)[0].copy()
    k[9, 2] = 0.0  # the left wrist not seen: the right arm and the shoulders still count
    sample, problem = tpose_measurements(Keypoints2D.from_triples(k))
    assert problem == "arm_joints_missing"
    assert np.isnan(sample[[0, 2]]).all() and np.isfinite(sample[[1, 3, 4]]).all()


def test_zero_length_arm_is_a_specific_error():
    k = tpose_keypoints(1)[0].copy()
    k[7, :2] = k[5, :2]  # elbow on the shoulder
    assert tpose_measurements(Keypoints2D.from_triples(k))[1] == "zero_length_arm"
    with pytest.raises(CalibrationError) as err:
        TPoseCalibrator().result()
    assert err.value.code == "no_tpose"
    with pytest.raises(CalibrationError, match="zero length"):
        robust_calibration(np.array([[0.5, 0.5, 80.0, 80.0, 100.0]] * 5))
