"""The pose model's own depth as a prior of the arm fitness (issue 15, point 2): BlazePose's world
landmarks decide the depth where one camera's 2D cannot (forward or backward, how far)."""

import numpy as np

from server.estimation.arm_kernels import ORTHOGRAPHIC
from server.estimation.arm_observation import ArmObservation, residuals
from server.estimation.arm_tracker import DECISIVE_DEPTH, world_targets
from server.estimation.kinematics import arm_points
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import START_POSTURE, PersonPipeline, PipelineConfig
from server.estimation.synthetic import Body, Camera, render
from server.estimation.templates import load_template
from server.protocol.stream import PersonKeypoints, world_array

CAM = Camera()
K = (CAM.fx, CAM.fy, CAM.cx, CAM.cy)
ARM = [[5, 7, 9], [6, 8, 10]]


def world17(arms_world: np.ndarray, sd_m: float, seed: int = 0) -> np.ndarray:
    """A pose model's 3D landmarks (T, 17, 3): the true arm joints plus noise, the rest unknown."""
    rng = np.random.default_rng(seed)
    w = np.full((len(arms_world), 17, 3), np.nan)
    for s in range(2):
        for j in range(3):
            w[:, ARM[s][j]] = arms_world[:, s, j] + rng.normal(0, sd_m, (len(w), 3))
    return w


def wrist_errors(truth_name: str, prior_world: float) -> np.ndarray:
    truth = load_template(truth_name).angles[::2]  # 15 frames/s: enough to see the mirror frames
    r = render(truth, [CAM], noise_px=2.0, seed=1)
    world = world17(r.arms_world, sd_m=0.03)
    # the length tolerance off: it removes most of these mirror frames itself (p95 0.23 without
    # the world prior), and this is the world prior's test
    ssga = SSGAConfig(agents=100, iterations=300, prior_world=prior_world, length_tolerance=0.0)
    pipe = PersonPipeline(PipelineConfig(ssga=ssga, intrinsics=K), seed=0)
    events = [pipe.push(k, i / 15, world[i]) for i, k in enumerate(r.keypoints[0])]
    est = np.array([e.joints3d for e in events]) / (CAM.fx / 2.0)  # pixels at 2 m -> metres
    rel = (est[:, :, 2] - est[:, :, 0]) - (r.arms_world[:, :, 2] - r.arms_world[:, :, 0])
    return np.linalg.norm(rel, axis=-1) / Body().arm_length


def test_world_landmarks_remove_the_mirror_solutions_of_a_forward_swing():
    without = wrist_errors("arms_forward", 0.0)
    with_world = wrist_errors("arms_forward", SSGAConfig().prior_world)
    assert np.percentile(without, 95) > 0.5  # one camera alone puts some frames' wrists behind the body
    assert np.percentile(with_world, 95) < 0.2
    assert np.median(with_world) < 0.05


def test_world_targets_take_the_model_directions_and_our_lengths():
    world = np.full((1, 17, 3), np.nan)
    world[0, [5, 7, 9]] = [[0.2, 0, 0], [0.2, 0.3, 0], [0.2, 0.3, -0.25]]  # left: down, then forward
    lengths = np.array([[100.0, 80.0], [100.0, 80.0]])
    targets, ok = world_targets(world, lengths)
    np.testing.assert_allclose(targets[0], [[0, 100, 0], [0, 100, -80]])
    # the upper arm lies in the image plane (its depth direction is not the model's to decide),
    # the forearm points at the camera; the right arm is unknown: no prior on it
    assert ok.tolist() == [[0.0, 1.0], [0.0, 0.0]]


def test_a_model_segment_near_the_image_plane_gives_no_depth_target():
    world = np.full((1, 17, 3), np.nan)
    lengths = np.full((2, 2), 100.0)
    for share in (0.0, 0.2, DECISIVE_DEPTH - 0.05, DECISIVE_DEPTH + 0.05, 0.7, 1.0):
        for sign in (1.0, -1.0):
            d = np.array([0.0, np.sqrt(1 - share**2), sign * share]) * 0.3  # a 0.3 m segment
            world[0, [5, 7, 9]] = [[0.2, 0, 0], [0.2, 0, 0] + d, [0.2, 0, 0] + 2 * d]
            _, ok = world_targets(world, lengths)
            assert ok[0].tolist() == [float(share >= DECISIVE_DEPTH)] * 2, (share, sign)


def _one_arm(g: np.ndarray, L: np.ndarray, model: np.ndarray) -> np.ndarray:
    """The residuals of one left arm seen exactly by one orthographic view, with the pose model's
    elbow and wrist `model` (about the shoulder) as depth targets of both segments."""
    pts = arm_points(g, L[0], L[1], "left")[1:]
    obs = ArmObservation(pts[None, None, :, :2].copy(), np.ones((1, 1, 2)), L[None], np.array([0]),
                         np.eye(3)[None, None].copy(), np.zeros((1, 1, 3)), np.zeros((1, 1, 2)), np.zeros((1, 1, 4)),
                         np.array([ORTHOGRAPHIC]), world=model[None], world_ok=np.ones((1, 2)))  # fmt: skip
    return residuals(g, 0, obs.packed(), (0.0, 0.0, 0.0, 0.05))


def test_the_model_depth_counts_only_against_its_direction():
    """Its direction is what the pose model gets right (73-91 % where decisive); its magnitude,
    scaled to our limbs, is 52 px of noise on real people, and pulled hanging forearms forward.
    Each segment costs only the part of its depth (the elbow's; the forearm's change) that points
    the other way from the model's, and the forearm's term does not count the elbow's again."""
    g = np.array([0.3, 0.2, 0.4, 0.8])
    L = np.array([100.0, 80.0])
    pts = arm_points(g, L[0], L[1], "left")[1:]
    elbow_z, fore_z = pts[0, 2], pts[1, 2] - pts[0, 2]
    assert abs(elbow_z) > 10 and abs(fore_z) > 10  # both segments have a depth to get wrong
    same = pts * [1.0, 1.0, 2.0]  # the model's depths twice ours, same directions
    res = _one_arm(g, L, same)
    np.testing.assert_allclose(res[:4], 0.0, atol=1e-9)  # the 2D fits exactly
    np.testing.assert_allclose(res[8:10], 0.0, atol=1e-9)
    mirrored = pts * [1.0, 1.0, -1.0]  # both segments pointing the other way
    np.testing.assert_allclose(_one_arm(g, L, mirrored)[8:10], np.sqrt(0.05) * np.array([elbow_z, fore_z]))
    forearm_only = pts.copy()
    forearm_only[1, 2] = pts[0, 2] - fore_z  # the model's elbow right, its forearm the other way
    np.testing.assert_allclose(_one_arm(g, L, forearm_only)[8:10], [0.0, np.sqrt(0.05) * fore_z], atol=1e-9)


def _flexion(arm: np.ndarray) -> np.ndarray:
    """Elbow flexion (degrees) of (..., 3, 3) shoulder, elbow, wrist."""
    u, f = arm[..., 1, :] - arm[..., 0, :], arm[..., 2, :] - arm[..., 1, :]
    c = (u * f).sum(-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(f, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def test_a_hanging_arm_stays_straight_when_the_model_bends_its_elbow_forward():
    """Arms hanging by the side (our users' commonest posture; issue 15's real recording: flexion
    MAE 16.0 deg against the flat lift's 11.0), seen well, and a pose model that, as BlazePose
    does there, points the forearms half their length towards the camera. The image decides the
    depth magnitude; the model's forearm direction agrees with a straight arm (it adds no depth
    against it), so the elbow stays far straighter: 31 deg of flexion error before (the model's
    bend taken over), 14 deg now, 7 deg without the model's depth at all (what is left: the
    stream's forearm is longer than its image, and the model's direction picks the forward tilt)."""
    truth = np.repeat(START_POSTURE[None], 20, axis=0)
    r = render(truth, [CAM], noise_px=2.0, seed=1)
    bent = r.arms_world.copy()
    fore = bent[:, :, 2] - bent[:, :, 1]
    flat = fore * [1.0, 1.0, 0.0]
    direction = np.sqrt(0.75) * flat / np.linalg.norm(flat, axis=-1, keepdims=True) + [0.0, 0.0, -0.5]
    bent[:, :, 2] = bent[:, :, 1] + direction * np.linalg.norm(fore, axis=-1, keepdims=True)
    world = world17(bent, sd_m=0.0)
    config = PipelineConfig(ssga=SSGAConfig(agents=100, iterations=300), intrinsics=K)
    pipe = PersonPipeline(config, seed=0)
    est = np.array([pipe.push(k, i / 15, world[i]).joints3d for i, k in enumerate(r.keypoints[0])])
    error = np.abs(_flexion(est) - _flexion(r.arms_world))[5:]  # after the first frames
    assert np.mean(_flexion(bent) - _flexion(r.arms_world)) > 25  # the model's elbow is well bent
    assert error.mean() < 20.0, error.mean()


def test_malformed_world_landmarks_are_ignored_not_fatal():
    short = PersonKeypoints(keypoints=[[0, 0, 1]] * 17, world=[[0, 0, 0]] * 5)
    assert world_array(short) is None
    nulls = PersonKeypoints(keypoints=[[0, 0, 1]] * 17, world=[[None, 0, 0]] * 17)
    assert np.isnan(world_array(nulls)[:, 0]).all()
    r = render(load_template("arms_side").angles[:5], [CAM])
    pipe = PersonPipeline(PipelineConfig(ssga=SSGAConfig(agents=30, iterations=30), intrinsics=K), seed=0)
    assert pipe.push(r.keypoints[0, 0], 0.0, np.full((17, 3), np.nan)).status == "tracking"
    assert pipe.push(r.keypoints[0, 1], 0.1, np.zeros((4, 3))).status == "tracking"  # wrong shape: no prior
