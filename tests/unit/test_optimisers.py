"""SSGA, PSO and least squares recover known arm poses; seeded runs repeat exactly."""

import numpy as np
import pytest

from server.estimation.arm_kernels import PERSPECTIVE
from server.estimation.arm_observation import ArmObservation, fitness
from server.estimation.kinematics import ARM_RANGES_BY_SIDE, arm_points
from server.estimation.optimisers import PSO, SSGA, LeastSquaresIK, SSGAConfig
from server.estimation.projection import Perspective

L = np.array([106.0, 88.0])
TRUTH = np.array([[0.4, 0.3, 1.2, 0.9], [0.4, 0.3, -1.2, -0.9], [0.0, 0.9, 0.4, 0.2], [0.0, 0.9, -0.4, -0.2]])
SIDE = np.array([0, 1, 0, 1])


def ortho_obs(truth=TRUTH, weight=None):
    pts = np.stack([arm_points(t, L[0], L[1], ("left", "right")[s]) for t, s in zip(truth, SIDE, strict=True)])
    anchor = np.tile([600.0, 500.0], (len(truth), 1))
    w = np.ones((len(truth), 2)) if weight is None else weight
    return ArmObservation.orthographic(pts[:, 1:, :2] + anchor[:, None], w, np.tile(L, (len(truth), 1)), SIDE, anchor)


def track(opt, obs, frames=3):
    for _ in range(frames):
        best = opt.solve(obs)
    return best


# The exact-fit tests run without the length tolerance (SSGAConfig's default since issue 15): with
# it an image shorter than the limb is fitted by overshooting it, which this fitness counts.
EXACT = SSGAConfig(length_tolerance=0.0)


@pytest.mark.parametrize("make", [lambda: SSGA(EXACT, seed=3), lambda: PSO(seed=3), lambda: LeastSquaresIK()])
def test_optimisers_fit_the_observed_joints(make):
    obs = ortho_obs()
    opt = make()
    opt.start_near(TRUTH + np.random.default_rng(0).normal(0, 0.3, TRUTH.shape), np.ones(4, dtype=bool))
    best = track(opt, obs)
    assert (fitness(best[:, None], obs) < 4.0).all()  # below 2 px rms per joint
    lo, hi = ARM_RANGES_BY_SIDE[SIDE, :, 0], ARM_RANGES_BY_SIDE[SIDE, :, 1]
    assert ((best >= lo - 1e-12) & (best <= hi + 1e-12)).all()


def test_ssga_converges_from_scratch_over_frames():
    obs = ortho_obs()
    opt = SSGA(seed=3)
    first = fitness(opt.solve(obs)[:, None], obs).mean()
    assert fitness(track(opt, obs, frames=8)[:, None], obs).mean() < 0.2 * first


def test_same_seed_same_result_other_seed_differs():
    obs = ortho_obs()
    a, b = track(SSGA(seed=7), obs), track(SSGA(seed=7), obs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, track(SSGA(seed=8), obs))


def test_inactive_lanes_keep_their_state():
    obs = ortho_obs()
    opt = SSGA(SSGAConfig(agents=60, iterations=100), seed=0)
    first = opt.solve(obs)
    moved = ortho_obs(TRUTH + np.array([0, 0, 0.3, 0.3]) * np.where(SIDE[:, None] == 0, 1, -1))
    second = opt.solve(moved, active=np.array([True, False, True, False]))
    np.testing.assert_array_equal(second[[1, 3]], first[[1, 3]])
    assert not np.array_equal(second[[0, 2]], first[[0, 2]])


def test_masked_joint_is_ignored():
    """With the wrist masked, only the elbow constrains the fit: any forearm is as good."""
    obs = ortho_obs(weight=np.array([[1.0, 0.0]] * 4))
    cand = TRUTH.copy()
    cand[:, 3] = 0.0 * cand[:, 3]  # a different elbow bend
    np.testing.assert_allclose(fitness(cand[:, None], obs), 0.0, atol=1e-9)


def test_guide_moves_the_start_with_the_template():
    """DTW-SSGA: a guide step puts the next frame's start where the template goes."""
    obs0 = ortho_obs()
    step = np.array([0.0, 0.0, 0.25, 0.0])
    target = TRUTH + step * np.where(SIDE[:, None] == 0, 1, -1)
    guided = SSGA(SSGAConfig(agents=100, iterations=0, init_noise=0.001), seed=0)
    plain = SSGA(SSGAConfig(agents=100, iterations=0, init_noise=0.001), seed=0)
    for opt in (guided, plain):
        opt.config.iterations = 600
        track(opt, obs0, frames=2)
        opt.config.iterations = 0
    obs1 = ortho_obs(target)
    g = guided.solve(obs1, guide=step * np.where(SIDE[:, None] == 0, 1, -1))
    p = plain.solve(obs1)
    assert fitness(g[:, None], obs1).mean() < fitness(p[:, None], obs1).mean()


def test_perspective_projection_fits_too():
    cam = Perspective(707.09, 707.09, 601.88, 601.88)
    anchor = np.tile([650.0, 600.0], (4, 1))
    trans = cam.anchor_3d(anchor)
    pts = np.stack([arm_points(t, L[0], L[1], ("left", "right")[s]) for t, s in zip(TRUTH, SIDE, strict=True)])
    target = cam.project_absolute(pts[:, 1:] + trans[:, None])
    obs = ArmObservation(target[:, None], np.ones((4, 1, 2)), np.tile(L, (4, 1)), SIDE,
                         np.broadcast_to(np.eye(3), (4, 1, 3, 3)).copy(), trans[:, None], anchor[:, None],
                         np.tile([707.09, 707.09, 601.88, 601.88], (4, 1, 1)), np.array([PERSPECTIVE]))  # fmt: skip
    assert fitness(TRUTH[:, None], obs).max() < 1e-9
    opt = SSGA(EXACT, seed=2)
    opt.start_near(TRUTH + np.random.default_rng(1).normal(0, 0.3, TRUTH.shape), np.ones(4, dtype=bool))
    assert (fitness(track(opt, obs)[:, None], obs) < 4.0).all()
