"""Eqs. 4.7-4.10: Sampson gating with constant-velocity replacement."""

import numpy as np

from server.estimation.multiview.correction import correct
from server.estimation.multiview.fundamental import eight_point
from server.estimation.multiview.rig import Camera, intrinsics, rotation_y


def scene(frames: int = 30):
    """Two cameras, 2 m away, 15° apart; 6 joints moving smoothly (constant velocity + curve)."""
    K = intrinsics(707.09, 1204, 1204)
    c1 = Camera(K=K, width=1204, height=1204, t=np.array([0.0, 0.0, 2.0]))
    R = rotation_y(np.radians(15.0))
    c2 = Camera(K=K, width=1204, height=1204, R=R, t=-R @ np.array([0.55, 0.2, -2.0]))
    rng = np.random.default_rng(3)
    base = rng.uniform(-0.4, 0.4, (6, 3))
    t = np.arange(frames)[:, None, None] / 30.0
    j = np.arange(6)[:, None]
    X = base + np.concatenate([0.3 * np.sin(2 * t + j), 0.2 * np.cos(3 * t + j), 0.3 * np.sin(t + 1 + j)], -1)
    calib = rng.uniform(-0.5, 0.5, (200, 3))
    F = eight_point(c1.project(calib), c2.project(calib))
    return F, c1.project(X), c2.project(X)


def test_clean_pairs_pass_untouched():
    F, p1, p2 = scene()
    fixed = correct(F, p1, p2, tau=2.0)
    assert not fixed.replaced1.any() and not fixed.replaced2.any()
    assert np.allclose(fixed.p1, p1) and np.allclose(fixed.p2, p2)


def test_an_outlier_is_replaced_by_its_prediction_in_the_view_it_is_in():
    F, p1, p2 = scene()
    bad1, bad2 = p1.copy(), p2.copy()
    bad1[10, 2, 1] += 60.0  # across the epipolar lines
    bad2[20, 4, 1] -= 45.0
    fixed = correct(F, bad1, bad2, tau=2.0)
    assert fixed.replaced1[10, 2] and not fixed.replaced2[10, 2]
    assert fixed.replaced2[20, 4] and not fixed.replaced1[20, 4]
    assert fixed.replaced1.sum() == 1 and fixed.replaced2.sum() == 1
    # Constant velocity over one frame of smooth motion: within a pixel of the truth.
    assert np.linalg.norm(fixed.p1[10, 2] - p1[10, 2]) < 1.0
    assert np.linalg.norm(fixed.p2[20, 4] - p2[20, 4]) < 1.0


def test_a_missing_joint_is_filled_and_a_long_gap_gives_up():
    F, p1, p2 = scene(frames=30)
    gap = p1.copy()
    gap[5, 0] = np.nan
    gap[12:, 3] = np.nan  # lost for good from frame 12
    fixed = correct(F, gap, p2, tau=2.0, coast=3, max_gap=10)
    assert fixed.replaced1[5, 0] and np.linalg.norm(fixed.p1[5, 0] - p1[5, 0]) < 1.0
    assert np.isfinite(fixed.p1[12:22, 3]).all()
    assert np.isnan(fixed.p1[23:, 3]).all()
    assert np.allclose(fixed.p2[:, 3], p2[:, 3])  # the view that still sees it is trusted
