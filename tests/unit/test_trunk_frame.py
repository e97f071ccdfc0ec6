"""The person's own axes from the pose model's trunk (issue 15): a camera that looks down at the
person, or a person with their back to it, keeps the arm model and its priors in the person's
axes, so the angles and the 3D arm follow the person and not the camera."""

import numpy as np

from server.estimation.arm_tracker import trunk_axes, trunk_frames
from server.estimation.calibration import BodyCalibration
from server.estimation.keypoints import JOINT
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.poses import limb_directions
from server.estimation.synthetic import Body, Camera, render
from server.estimation.templates import load_template

PERSON = np.array([0.0, 0.0, 2.5])


def looking_at(centre: np.ndarray) -> Camera:
    """A camera at `centre` (world, y down) looking at the person's shoulders, image x level."""
    z = PERSON - centre
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    rot = np.stack([x, np.cross(z, x), z])
    return Camera(rotation=rot, translation=-rot @ centre)


def landmarks(cam: Camera, r, sd_m: float, seed: int) -> np.ndarray:
    """A pose model's 3D landmarks (T, 17, 3), camera axes: the true joints plus noise."""
    rng = np.random.default_rng(seed)
    t = len(r.arms_world)
    world = np.zeros((t, 17, 3))
    for name, offset in Body().still_joints().items():
        world[:, JOINT[name]] = PERSON + offset
    for s, side in enumerate(("left", "right")):
        for j, joint in enumerate(("shoulder", "elbow", "wrist")):
            world[:, JOINT[f"{side}_{joint}"]] = r.arms_world[:, s, j]
    return world @ cam.rotation.T + rng.normal(0.0, sd_m, world.shape)  # rotation only: hip-centred


def estimated(cam: Camera, trunk_frame: bool, motion: str) -> tuple[np.ndarray, object, list]:
    """A template motion seen by `cam` (2 px noise, landmarks with 3 cm noise) and one camera's
    estimate of each frame: (the true angles, the rendering, the pose events)."""
    truth = load_template(motion).angles
    r = render(truth, [cam], position=tuple(PERSON), noise_px=2.0, seed=2)
    world = landmarks(cam, r, 0.03, seed=3)
    # without the length tolerance (on by default since issue 15's third round): its own effect
    # here, arms_forward under the camera looking down, is 11 -> 13.6 degrees, docs/estimation.md
    ssga = SSGAConfig(agents=100, iterations=250, length_tolerance=0.0)
    config = PipelineConfig(ssga=ssga, trunk_frame=trunk_frame, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy))
    pipe = PersonPipeline(config, seed=0)
    return truth, r, [pipe.push(k, i / 30, world[i]) for i, k in enumerate(r.keypoints[0])]


def elevation_errors(cam: Camera, trunk_frame: bool, motion: str = "arms_up") -> np.ndarray:
    _, r, events = estimated(cam, trunk_frame, motion)
    est = np.array([e.joints3d for e in events])
    upper = est[:, :, 1] - est[:, :, 0]
    true_upper = (r.arms_world[:, :, 1] - r.arms_world[:, :, 0]) @ cam.rotation.T
    down = cam.rotation @ np.array([0.0, 1.0, 0.0])  # the person's down in camera axes

    def elev(u):
        return np.degrees(np.arccos(np.clip((u @ down) / np.linalg.norm(u, axis=-1), -1, 1)))

    return np.abs(elev(upper) - elev(true_upper))


def test_trunk_frames_are_the_persons_axes_in_camera_axes():
    cam = looking_at(PERSON + [0.0, -1.4, -2.0])  # above and in front: looking down 35 degrees
    w = np.full((1, 17, 3), np.nan)
    for name, offset in Body().still_joints().items():
        w[0, JOINT[name]] = offset
    w[0, 5], w[0, 6] = [0.19, 0.0, 0.0], [-0.19, 0.0, 0.0]
    frames = trunk_frames(trunk_axes(w @ cam.rotation.T))
    np.testing.assert_allclose(frames[0], cam.rotation, atol=1e-12)  # camera <- person (= world here)
    assert np.allclose(trunk_frames(trunk_axes(w))[0], np.eye(3))  # facing a level camera: the camera's axes
    back = w.copy()
    back[..., [0, 2]] *= -1  # turned round: their left shoulder on the image's left
    np.testing.assert_allclose(trunk_frames(trunk_axes(back))[0], np.diag([-1.0, 1.0, -1.0]), atol=1e-12)
    unknown = w.copy()
    unknown[0, 11] = np.nan
    lying = w[..., [1, 0, 2]]  # trunk along the image's x
    assert np.allclose(trunk_frames(trunk_axes(np.concatenate([unknown, lying])))[0], np.eye(3))
    assert np.allclose(trunk_frames(trunk_axes(lying))[0], np.eye(3))


def upper_arm_direction_errors(cam: Camera, trunk_frame: bool, motion: str) -> np.ndarray:
    """Degrees between the estimated angles' upper arms and the true angles' (both in the
    person's axes: what templates, poses and games read)."""
    truth, _, events = estimated(cam, trunk_frame, motion)
    angles = np.array([e.angles for e in events])
    cos = (limb_directions(angles) * limb_directions(truth)).sum(-1)[:, [0, 2]]
    return np.degrees(np.arccos(np.clip(cos, -1, 1)))


def test_the_angles_under_a_camera_looking_down_are_the_persons():
    cam = looking_at(PERSON + [0.0, -1.4, -2.0])  # above and in front: looking down 35 degrees
    for motion in ("arms_up", "arms_forward"):
        with_frame = upper_arm_direction_errors(cam, True, motion).mean()
        without = upper_arm_direction_errors(cam, False, motion).mean()
        assert with_frame < 12.0 and with_frame < 0.6 * without, (motion, with_frame, without)


def test_a_person_with_their_back_to_the_camera_is_measured_in_their_own_axes():
    cam = looking_at(PERSON + [0.0, -0.3, 2.5])  # behind the person, who swings the arms forwards
    with_frame, without = elevation_errors(cam, True, "arms_forward"), elevation_errors(cam, False, "arms_forward")
    assert np.mean(with_frame) < 6.0, np.mean(with_frame)
    assert np.mean(with_frame) < 0.6 * np.mean(without), (np.mean(with_frame), np.mean(without))


def test_a_person_leaning_far_sideways_keeps_their_own_axes():
    """Seen 65 degrees from upright (a deep side bend, or a phone on its side), the arm model
    stays in the person's axes: a trunk cut off at 60 degrees fell back to the camera's, where a
    raised arm crosses the midline and the shoulder limits refuse the 2D (issue 15: on the shared
    recording, a person bending 45-64 degrees sideways in cam04)."""
    level = looking_at(PERSON + [0.0, -0.3, -2.5])
    a = np.radians(65.0)
    roll = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    cam = Camera(rotation=roll @ level.rotation, translation=roll @ level.translation)
    with_frame, without = elevation_errors(cam, True, "arms_up"), elevation_errors(cam, False, "arms_up")
    assert np.mean(with_frame) < 6.0, np.mean(with_frame)
    assert np.mean(with_frame) < 0.6 * np.mean(without), (np.mean(with_frame), np.mean(without))


def test_the_default_tolerance_keeps_long_limbs_out_of_spurious_depth():
    """Issue 15, round 3: the stream's limbs are a few % long (on the shared recording the upper arm
    is 1.06x the reference per frame, upper quartile 1.15x), and without the tolerance a segment
    in the body's plane seen from a camera looking down is tilted into depth to use up the excess.
    Limbs 8 % long, one camera 1.2 m above the shoulders and 2.2 m in front, landmarks with 3 cm
    noise: the default (0.05) against none."""
    cam = looking_at(PERSON + [0.0, -1.2, -2.2])
    down = cam.rotation @ np.array([0.0, 1.0, 0.0])
    body, px_per_m = Body(), cam.fx / PERSON[2]

    def elevation_error(tolerance: float, motion: str) -> float:
        r = render(load_template(motion).angles, [cam], position=tuple(PERSON), noise_px=2.0, seed=2)
        world = landmarks(cam, r, 0.03, seed=3)
        ssga = SSGAConfig(agents=100, iterations=250, length_tolerance=tolerance)
        pipe = PersonPipeline(PipelineConfig(ssga=ssga, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy)), seed=0)
        long = 1.08 * px_per_m
        pipe.calibrate_with(BodyCalibration(upper_arm=np.full(2, body.upper_arm * long),
                                            forearm=np.full(2, body.forearm * long),
                                            shoulder_width=body.shoulder_width * px_per_m, frames=30))  # fmt: skip
        est = np.array([pipe.push(k, i / 30, world[i]).joints3d for i, k in enumerate(r.keypoints[0])])
        upper = est[:, :, 1] - est[:, :, 0]
        true_upper = (r.arms_world[:, :, 1] - r.arms_world[:, :, 0]) @ cam.rotation.T

        def elevation(u: np.ndarray) -> np.ndarray:
            return np.degrees(np.arccos(np.clip((u @ down) / np.linalg.norm(u, axis=-1), -1, 1)))

        return float(np.mean(np.abs(elevation(upper) - elevation(true_upper))))

    for motion in ("arms_side", "pose3"):
        default, none = elevation_error(SSGAConfig().length_tolerance, motion), elevation_error(0.0, motion)
        assert default < 0.7 * none, (motion, default, none)
