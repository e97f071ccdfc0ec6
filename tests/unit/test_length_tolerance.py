"""`SSGAConfig.length_tolerance` (one view; 0.05 by default since issue 15's third round, what it
does to a whole stream is in test_trunk_frame.py): the projected segment may overshoot
the observed one along its direction by up to tolerance x its length for free, so that a model
limb longer than its image need not be pointed into depth; a shortfall and any miss across the
segment count in full, and two views never get it."""

import numpy as np

from server.estimation.arm_kernels import ORTHOGRAPHIC
from server.estimation.arm_observation import ArmObservation, residuals
from server.estimation.kinematics import arm_points

G = np.array([0.0, 0.0, 0.1, 0.05])  # a left arm hanging relaxed, in the image plane
L = np.array([100.0, 80.0])


def _residuals(observed: np.ndarray, tolerance: float, views: int = 1) -> np.ndarray:
    obs = ArmObservation(np.repeat(observed[None, None, :, :2], views, 1), np.ones((1, views, 2)), L[None],
                         np.array([0]), np.repeat(np.eye(3)[None, None], views, 1), np.zeros((1, views, 3)),
                         np.zeros((1, views, 2)), np.zeros((1, views, 4)),
                         np.array([ORTHOGRAPHIC] * views))  # fmt: skip
    return residuals(G, 0, obs.packed(), (0.0, 0.0, 0.0, 0.0, 0.0, tolerance))[: 4 * views]


def test_an_image_shorter_than_the_model_by_less_than_the_tolerance_is_free():
    pts = arm_points(G, L[0], L[1], "left")[1:]
    shorter = pts * 0.95  # both segments' images 5 % shorter, same directions
    assert np.abs(_residuals(shorter, 0.0)).max() > 3  # counted without the tolerance
    np.testing.assert_allclose(_residuals(shorter, 0.1), 0.0, atol=1e-9)
    much = pts * 0.8  # 20 % shorter: the 10 % beyond the tolerance counts, along the segment
    res = _residuals(much, 0.1)
    image = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], pts[:, :2]]), axis=0), axis=1)  # segments' images
    np.testing.assert_allclose(res[[0, 2]], 0.2 * image - 0.1 * L, rtol=1e-6)
    np.testing.assert_allclose(res[[1, 3]], 0.0, atol=1e-9)


def test_a_longer_image_or_a_miss_across_the_segment_counts_in_full():
    """Each joint's miss is taken along its segment's image (the segment's own length miss: the
    wrist's does not carry the elbow's again) and across it."""
    pts = arm_points(G, L[0], L[1], "left")[1:]
    image = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], pts[:, :2]]), axis=0), axis=1)
    np.testing.assert_allclose(_residuals(pts * 1.05, 0.1), [-0.05 * image[0], 0, -0.05 * image[1], 0], atol=1e-9)
    sideways = pts + [[7.0, 0.0, 0.0], [7.0, 0.0, 0.0]]  # the arm hangs vertically: x is across it
    per_joint = [np.linalg.norm(_residuals(sideways, t).reshape(2, 2), axis=1) for t in (0.1, 0.0)]
    np.testing.assert_allclose(*per_joint, rtol=0.02)


def test_two_views_get_no_tolerance():
    pts = arm_points(G, L[0], L[1], "left")[1:]
    shorter = pts * 0.95
    np.testing.assert_allclose(_residuals(shorter, 0.1, views=2), _residuals(shorter, 0.0, views=2))
