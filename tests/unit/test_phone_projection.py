"""One phone, no intrinsics declared (issue 15, round 3): `taiso estimate` fits a pinhole camera
at a typical phone's focal length, not an orthographic one, and turns the pose model's landmarks
from its crop's axes (looking along the person's viewing ray) into the camera's. A person off the
image centre is seen along their ray; an orthographic fit reads that as a tilt of every segment
with depth (on the shared recording the people are 10-16 degrees off the axis)."""

import numpy as np

from server.estimation.arm_tracker import ArmTracker
from server.estimation.multiview.focal import FocalPrior
from server.estimation.optimisers import SSGA, SSGAConfig
from server.estimation.projection import Perspective
from server.estimation.stream_estimation import EstimationOptions, StreamEstimator, phone_intrinsics
from server.estimation.synthetic import Camera, render
from server.estimation.templates import load_template
from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    Intrinsics,
    PersonKeypoints,
    StreamHeader,
)
from server.realtime.estimation_link import realtime_pipeline

W, H = 1080, 1920  # a portrait phone
F = FocalPrior().focal(W, H)
PHONE = Camera(fx=F, fy=F, cx=W / 2, cy=H / 2, width=W, height=H)
POSITION = (0.0, -0.8, 3.0)  # shoulders 0.8 m above the axis at 3 m: 15 degrees, the frame's upper half
NAMES = ("shoulder", "elbow", "wrist")


def test_phone_intrinsics_are_the_focal_priors_centre():
    assert phone_intrinsics(W, H) == (F, F, W / 2, H / 2)


def test_ray_axes_turn_the_optical_axis_onto_the_shoulders_ray():
    tracker = ArmTracker(2, SSGA(), Perspective(1500.0, 1500.0, 540.0, 960.0))
    rot = tracker.ray_axes(np.array([[[800.0, 100.0], [1000.0, 100.0]], [[540.0, 960.0], [540.0, 960.0]]]))
    ray = np.array([360.0, -860.0, 1500.0]) / np.linalg.norm([360.0, -860.0, 1500.0])
    np.testing.assert_allclose(rot[0] @ [0.0, 0.0, 1.0], ray, atol=1e-12)
    np.testing.assert_allclose(rot[0] @ rot[0].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rot[1], np.eye(3))  # on the axis


def elevation_errors(projection: str, motion: str) -> np.ndarray:
    """One phone stream without intrinsics (sigma 2 px), the pose model's landmarks in its crop's
    axes with 3 cm noise; degrees between the 3D upper arms' elevations and the truth's."""
    truth = load_template(motion).angles
    r = render(truth, [PHONE], position=POSITION, noise_px=2.0, seed=4)
    ray = np.array(POSITION) / np.linalg.norm(POSITION)
    s = np.hypot(ray[0], ray[1])
    k = np.array([[0.0, 0.0, ray[0]], [0.0, 0.0, ray[1]], [-ray[0], -ray[1], 0.0]])
    crop = np.eye(3) + k + k @ k * ((1 - ray[2]) / s**2)  # camera <- crop axes
    world = (r.joints_world - r.joints_world[:, [11, 12]].mean(1, keepdims=True)) @ crop  # crop axes
    world += np.random.default_rng(5).normal(0.0, 0.03, world.shape)
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=30.0,
                          cameras=[CameraInfo(id="phone", width=W, height=H)])  # fmt: skip
    ssga = SSGAConfig(agents=100, iterations=250)
    est = StreamEstimator(header, EstimationOptions(ssga=ssga, projection=projection))
    upper = []
    for i, kp in enumerate(r.keypoints[0]):
        person = PersonKeypoints(id=0, keypoints=kp.tolist(), world=world[i].tolist())
        (rec,) = est.frame(FrameLine(camera="phone", t=i / 30, frame=i, people=[person]))
        j = rec["joints3d"]
        upper.append([np.subtract(j[f"{side}_elbow"], j[f"{side}_shoulder"]) for side in ("left", "right")])
    true_upper = r.arms_world[:, :, 1] - r.arms_world[:, :, 0]

    def elevation(u: np.ndarray) -> np.ndarray:
        return np.degrees(np.arccos(np.clip(u[..., 1] / np.linalg.norm(u, axis=-1), -1, 1)))

    return np.abs(elevation(np.array(upper)) - elevation(true_upper))


def test_a_person_high_in_a_phones_frame_gets_their_upper_arms_right():
    for motion in ("arms_forward", "arms_side"):
        auto, ortho = elevation_errors("auto", motion).mean(), elevation_errors("orthographic", motion).mean()
        assert auto < 6.0, (motion, auto, ortho)
        if motion == "arms_forward":  # segments with depth: the orthographic fit tilts them
            assert auto < 0.6 * ortho, (motion, auto, ortho)


def test_the_live_server_uses_the_same_phone_camera():
    """The server's pipelines (phones declare no intrinsics: a browser cannot read them) get the
    pinhole camera `taiso estimate` uses, and a declared one wins."""
    phone = realtime_pipeline(None, 0, CameraInfo(id="phone", width=W, height=H))
    assert isinstance(phone.tracker.projection, Perspective)
    assert phone.config.intrinsics == phone_intrinsics(W, H)
    k = Intrinsics(fx=1700.0, fy=1700.0, cx=530.0, cy=950.0)
    declared = realtime_pipeline(None, 0, CameraInfo(id="phone", width=W, height=H, intrinsics=k))
    assert declared.config.intrinsics == (1700.0, 1700.0, 530.0, 950.0)
