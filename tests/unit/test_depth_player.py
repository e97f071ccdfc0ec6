"""The depth player's keypoints (issue 20): the skeleton's joints projected into the depth camera's
image with its intrinsics, COCO-17 order, the metric joints as hip-centred world landmarks."""

from __future__ import annotations

import numpy as np

from server.estimation.depth.body import BodyShape, J, joints
from server.estimation.depth.frames import DepthIntrinsics
from server.estimation.depth.skeleton import T_POSE
from server.protocol.stream import keypoint_array, keypoint_problem
from server.realtime.depth_player import COCO_FROM_BODY, keypoints_of


def test_joints_are_projected_with_the_intrinsics_and_sent_as_world_landmarks():
    k = DepthIntrinsics(320, 240, 280.0, 290.0, 160.0, 118.0)
    body = joints(BodyShape(), T_POSE, np.array([0.1, -0.3, 2.5]))
    person = keypoints_of(body, k)
    assert keypoint_problem(person) is None
    kps = keypoint_array(person)
    for i, name in enumerate(COCO_FROM_BODY):
        if name is None:  # eyes and ears: not in the depth body
            assert np.isnan(kps[i, :2]).all() and kps[i, 2] == 0
            continue
        x, y, z = body[J[name]]
        assert np.allclose(kps[i, :2], [280 * x / z + 160, 290 * y / z + 118])
    assert kps[5, 0] > kps[6, 0]  # the person's left shoulder on the image's right (they face the camera)
    assert kps[9, 0] > kps[5, 0] > kps[6, 0] > kps[10, 0]  # a T-pose: wrists outside the shoulders
    world = np.array([[np.nan if v is None else v for v in p] for p in person.world])
    assert np.allclose((world[11] + world[12]) / 2, 0, atol=1e-9)  # origin at the hip midpoint
    assert np.allclose(world[5] - world[6], body[J["left_shoulder"]] - body[J["right_shoulder"]])


def test_a_joint_behind_the_camera_is_not_in_the_image():
    body = joints(BodyShape(), T_POSE, np.array([0.0, -0.3, 0.2]))  # so close that the feet are behind
    body[J["left_hand"], 2] = -0.1
    kps = keypoint_array(keypoints_of(body, DepthIntrinsics.default()))
    assert np.isnan(kps[9, :2]).all() and kps[9, 2] == 0
