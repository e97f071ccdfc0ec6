"""The DH arm model realises the four motions of SPEC §2, for both arms, batched."""

import numpy as np
import pytest

from server.estimation.kinematics import (
    ARM_CHAINS,
    ARM_RANGES,
    arm_points,
    body_points,
    both_arms,
    chain_frames,
    dh_matrix,
    full_body,
)

L1, L2 = 0.30, 0.25
SIGN = {"left": 1.0, "right": -1.0}  # theta3, theta4 sign of each side (Table 3.4)


def pts(side, t1=0.0, t2=0.0, t3=0.0, t4=0.0):
    s = SIGN[side]
    return arm_points(np.array([t1, t2, s * t3, s * t4]), L1, L2, side)


def test_dh_matrix_is_eq_3_19():
    t = dh_matrix(0.3, 0.2, 0.5, 0.7)
    ct, st, ca, sa = np.cos(0.3), np.sin(0.3), np.cos(0.7), np.sin(0.7)
    expected = np.array([[ct, -st * ca, st * sa, 0.5 * ct], [st, ct * ca, -ct * sa, 0.5 * st],
                         [0, sa, ca, 0.2], [0, 0, 0, 1]])  # fmt: skip
    np.testing.assert_allclose(t, expected)


@pytest.mark.parametrize("side", ["left", "right"])
def test_rest_pose_hangs_down(side):
    p = pts(side)
    np.testing.assert_allclose(p[1], [0, L1, 0], atol=1e-12)
    np.testing.assert_allclose(p[2], [0, L1 + L2, 0], atol=1e-12)


@pytest.mark.parametrize("side", ["left", "right"])
def test_theta3_half_pi_is_the_t_pose(side):
    p = pts(side, t3=np.pi / 2)
    out = 1.0 if side == "left" else -1.0  # the left arm is on image right for a facing person
    np.testing.assert_allclose(p[1], [out * L1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(p[2], [out * (L1 + L2), 0, 0], atol=1e-12)


@pytest.mark.parametrize("side", ["left", "right"])
def test_theta2_moves_the_hand_towards_the_camera(side):
    p = pts(side, t2=np.pi / 2)
    assert p[2][2] == pytest.approx(-(L1 + L2))  # z < 0 is towards the camera
    assert abs(p[2][0]) < 1e-12 and abs(p[2][1]) < 1e-12
    # from a T-pose too: swings the outstretched arm forward
    assert pts(side, t2=0.5, t3=np.pi / 2)[2][2] < -0.2


@pytest.mark.parametrize("side", ["left", "right"])
def test_theta4_bends_the_elbow_forward(side):
    straight, bent = pts(side), pts(side, t4=np.pi / 2)
    np.testing.assert_allclose(bent[1], straight[1])
    np.testing.assert_allclose(bent[2], [0, L1, -L2], atol=1e-12)


@pytest.mark.parametrize("side", ["left", "right"])
def test_theta1_moves_the_wrist_only_when_the_elbow_is_bent(side):
    for t1 in (-1.0, 0.5, 1.4):
        np.testing.assert_allclose(pts(side, t1=t1, t3=1.0), pts(side, t3=1.0), atol=1e-12)
    bent0 = pts(side, t3=np.pi / 2, t4=np.pi / 2)
    bent1 = pts(side, t1=np.pi / 2, t3=np.pi / 2, t4=np.pi / 2)
    np.testing.assert_allclose(bent0[1], bent1[1], atol=1e-12)  # elbow stays
    np.testing.assert_allclose(bent0[2], [SIGN[side] * L1, 0, -L2], atol=1e-12)  # forearm forward
    np.testing.assert_allclose(bent1[2], [SIGN[side] * L1, -L2, 0], atol=1e-12)  # forearm up


def test_limb_lengths_are_kept_everywhere():
    rng = np.random.default_rng(0)
    for side in ("left", "right"):
        r = ARM_RANGES[side]
        q = rng.uniform(r[:, 0], r[:, 1], size=(500, 4))
        p = arm_points(q, L1, L2, side)
        np.testing.assert_allclose(np.linalg.norm(p[:, 1] - p[:, 0], axis=-1), L1)
        np.testing.assert_allclose(np.linalg.norm(p[:, 2] - p[:, 1], axis=-1), L2)


def test_right_arm_mirrors_the_left():
    rng = np.random.default_rng(1)
    q = rng.uniform(ARM_RANGES["left"][:, 0], ARM_RANGES["left"][:, 1], size=(50, 4))
    mirror_q = q * np.array([1, 1, -1, -1])
    left, right = arm_points(q, L1, L2, "left"), arm_points(mirror_q, L1, L2, "right")
    np.testing.assert_allclose(right * np.array([-1, 1, 1]), left, atol=1e-12)


def test_batched_over_any_leading_axes():
    q = np.zeros((7, 3, 5, 4))  # population x people x frames x joints
    lengths = {"l1": np.full((3, 5), L1), "l2": np.full((3, 5), L2)}
    frames = chain_frames(ARM_CHAINS["left"], q, lengths)
    assert frames.shape == (7, 3, 5, 5, 4, 4)
    arms = both_arms(np.zeros((4, 2, 2, 4)), np.full((4, 2, 2), L1), np.full((4, 2, 2), L2), np.full((4, 2), 0.4))
    assert arms.shape == (4, 2, 2, 3, 3)
    np.testing.assert_allclose(arms[..., 0, 0, 0], 0.2)  # left shoulder at +half width
    np.testing.assert_allclose(arms[..., 1, 0, 0], -0.2)


def test_full_body_table_uses_the_same_dh_code():
    parts = full_body(shoulder_width=0.4, hip_width=0.3)
    lengths = dict(l1=0.3, l2=0.25, head=0.25, torso=0.5, thigh=0.45, shank=0.4)
    rest = body_points(parts, np.zeros(20), lengths)
    assert rest["head.head"][1] == pytest.approx(-0.25)  # above the shoulders (y down)
    assert rest["torso.hip_centre"][1] == pytest.approx(0.5)
    np.testing.assert_allclose(rest["left_leg.ankle"], [0.15, 1.35, 0], atol=1e-12)
    np.testing.assert_allclose(rest["right_leg.ankle"], [-0.15, 1.35, 0], atol=1e-12)
    q = np.zeros(20)
    q[13] = q[15] = np.pi / 2  # left hip flexion and knee: sitting
    sit = body_points(parts, q, lengths)
    np.testing.assert_allclose(sit["left_leg.knee"], [0.15, 0.5, -0.45], atol=1e-12)
    np.testing.assert_allclose(sit["left_leg.ankle"], [0.15, 0.9, -0.45], atol=1e-12)
    q = np.zeros(20)
    q[10] = 0.5  # lean forward: the hips stay behind the shoulders
    assert body_points(parts, q, lengths)["torso.hip_centre"][2] > 0.2
    q = np.zeros(20)
    q[8] = 0.4  # nod forward
    assert body_points(parts, q, lengths)["head.head"][2] < -0.05
