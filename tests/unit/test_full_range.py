"""Full range of motion (issue 15 point 3): arms overhead are inside the arm model, the shoulder's
limits depend on the direction, and the estimator and the pose classifier follow arms to 180°."""

import numpy as np

from server.estimation.arm_kernels import shoulder_limit_excess
from server.estimation.kinematics import ARM_RANGES, arm_points
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.poses import classify
from server.estimation.synthetic import Camera, render
from server.estimation.templates import expand_keyframes

CAM = Camera()
REST = [[0.0, 0.0, 0.1, 0.05], [0.0, 0.0, -0.1, -0.05]]


def elevation(upper: np.ndarray) -> np.ndarray:
    """Degrees between the upper arm and straight down (+y), whatever the parametrisation."""
    u = upper / np.linalg.norm(upper, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(u[..., 1], -1, 1)))


def test_theta3_reaches_straight_overhead_on_both_sides():
    for side, sign in (("left", 1.0), ("right", -1.0)):
        assert ARM_RANGES[side][2, 0 if sign < 0 else 1] == sign * np.pi
        elbow = arm_points(np.array([0.0, 0.0, sign * np.pi, 0.0]), 1.0, 1.0, side)[1]
        np.testing.assert_allclose(elbow, [0, -1, 0], atol=1e-12)


def test_shoulder_limits_depend_on_the_direction():
    inside = [(0, 1, 0), (0, -1, 0), (1, 0, 0), (0, 0, -1), (-0.6, 0, -0.8), (0, 0.8, 0.6)]
    for x, y, z in inside:  # down, overhead, sideways, forward, across the chest, 37° behind
        assert shoulder_limit_excess(x, y, z, 1.0, 0) == (0.0, 0.0)
    behind, _ = shoulder_limit_excess(0.0, 0.0, 1.0, 1.0, 0)  # straight back at shoulder height
    assert behind > 0.2
    _, medial = shoulder_limit_excess(-0.9, 0.44, 0.0, 1.0, 0)  # through the trunk
    assert medial > 0.5
    assert shoulder_limit_excess(0.9, 0.44, 0.0, 1.0, 1)[1] > 0.5  # the right arm mirrors


def test_arms_raised_overhead_are_tracked_and_classified():
    up = [[0.0, 0.0, 3.05, 0.05], [0.0, 0.0, -3.05, -0.05]]
    truth = expand_keyframes([0.0, 2.0, 3.0], np.array([REST, up, up]), 30.0)
    r = render(truth, [CAM], noise_px=2.0, seed=4)
    pipe = PersonPipeline(PipelineConfig(ssga=SSGAConfig(agents=100, iterations=300),
                                         intrinsics=(CAM.fx, CAM.fy, CAM.cx, CAM.cy)), seed=0)  # fmt: skip
    events = [pipe.push(k, i / 30) for i, k in enumerate(r.keypoints[0])]
    held = events[-20:]
    est = np.array([e.joints3d for e in held])
    got = elevation(est[:, :, 1] - est[:, :, 0])
    want = elevation(r.arms_world[-20:, :, 1] - r.arms_world[-20:, :, 0])
    assert want.min() > 170 and np.median(np.abs(got - want)) < 4 and np.abs(got - want).max() < 15
    assert [e.pose for e in held].count("arms_up") >= 0.9 * len(held), [e.pose for e in held]
    assert classify(np.array(up))[0] == "arms_up" and classify(np.array([up[0], REST[1]]))[0] == "left_up"


def test_overhead_elevations_135_to_180_are_fitted_when_raised_sideways():
    """Ground truth across the overhead range, raised sideways (θ3 = elevation) and held for a
    second. Raised forwards short of vertical (θ3 = 180°, θ2 = 180° − elevation) is NOT fitted
    yet: one camera puts such an arm 11-17° too high at 135-165° (docs/estimation.md), so it is
    not asserted here."""
    cfg = PipelineConfig(ssga=SSGAConfig(agents=100, iterations=250), intrinsics=(CAM.fx, CAM.fy, CAM.cx, CAM.cy))
    for deg in (135, 150, 165, 180):
        e = np.radians(deg)
        held = [[0.0, 0.0, e, 0.1], [0.0, 0.0, -e, -0.1]]
        truth = expand_keyframes([0.0, 1.0, 2.0], np.array([REST, held, held]), 30.0)
        r = render(truth, [CAM], noise_px=2.0, seed=deg)
        pipe = PersonPipeline(cfg, seed=0)
        events = [pipe.push(k, i / 30) for i, k in enumerate(r.keypoints[0])][-20:]
        est = np.array([ev.joints3d for ev in events])
        got = elevation(est[:, :, 1] - est[:, :, 0])
        want = elevation(r.arms_world[-20:, :, 1] - r.arms_world[-20:, :, 0])
        assert abs(want.mean() - deg) < 1.0
        assert np.median(np.abs(got - want)) < 4, (deg, got.mean(0))
        assert [ev.pose for ev in events].count("arms_up") >= 0.9 * len(events), deg


def test_the_classifier_names_the_whole_overhead_range():
    """135-180 deg, straight or with the elbow a little bent: the template's held posture stops at
    ~149 deg, so straight overhead with a bent elbow used to fall outside every pose ("unknown")."""
    for deg in (135, 150, 165, 180):
        e = np.radians(deg)
        for bend in (0.0, 0.5):
            both = np.array([[0.0, 0.0, e, bend], [0.0, 0.0, -e, -bend]])
            assert classify(both)[0] == "arms_up", (deg, bend)
            assert classify(np.array([both[0], REST[1]]))[0] == "left_up", (deg, bend)
            assert classify(np.array([REST[0], both[1]]))[0] == "right_up", (deg, bend)
    assert classify(np.array(REST))[0] == "rest"
