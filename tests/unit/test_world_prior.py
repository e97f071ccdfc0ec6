"""The pose model's own depth as a prior of the arm fitness (issue 15, point 2): BlazePose's world
landmarks decide the depth where one camera's 2D cannot (forward or backward, how far)."""

import numpy as np

from server.estimation.arm_kernels import ORTHOGRAPHIC
from server.estimation.arm_observation import ArmObservation, residuals
from server.estimation.arm_tracker import DECISIVE_DEPTH, world_targets
from server.estimation.kinematics import arm_points
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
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
    config = PipelineConfig(ssga=SSGAConfig(agents=100, iterations=300, prior_world=prior_world), intrinsics=K)
    pipe = PersonPipeline(config, seed=0)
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


def test_the_forearm_term_weighs_the_forearm_depth_not_the_elbow_miss_again():
    """The pose model's elbow depth off by 30 px with its forearm direction right: the elbow term
    carries the miss, the forearm term none (an absolute wrist target counted it twice)."""
    g = np.array([[0.3, 0.2, 0.4, 0.8]])
    L = np.array([[100.0, 80.0]])
    pts = arm_points(g[0], L[0, 0], L[0, 1], "left")[1:]  # elbow, wrist about the shoulder
    model = (pts + [0.0, 0.0, 30.0])[None]
    obs = ArmObservation(pts[None, None, :, :2].copy(), np.ones((1, 1, 2)), L, np.array([0]),
                         np.eye(3)[None, None].copy(), np.zeros((1, 1, 3)), np.zeros((1, 1, 2)), np.zeros((1, 1, 4)),
                         np.array([ORTHOGRAPHIC]), world=model, world_ok=np.ones((1, 2)))  # fmt: skip
    res = residuals(g[0], 0, obs.packed(), (0.0, 0.0, 0.0, 0.05))
    np.testing.assert_allclose(res[:4], 0.0, atol=1e-9)  # the 2D fits exactly
    np.testing.assert_allclose(res[8:10], [np.sqrt(0.05) * -30.0, 0.0], atol=1e-9)


def test_malformed_world_landmarks_are_ignored_not_fatal():
    short = PersonKeypoints(keypoints=[[0, 0, 1]] * 17, world=[[0, 0, 0]] * 5)
    assert world_array(short) is None
    nulls = PersonKeypoints(keypoints=[[0, 0, 1]] * 17, world=[[None, 0, 0]] * 17)
    assert np.isnan(world_array(nulls)[:, 0]).all()
    r = render(load_template("arms_side").angles[:5], [CAM])
    pipe = PersonPipeline(PipelineConfig(ssga=SSGAConfig(agents=30, iterations=30), intrinsics=K), seed=0)
    assert pipe.push(r.keypoints[0, 0], 0.0, np.full((17, 3), np.nan)).status == "tracking"
    assert pipe.push(r.keypoints[0, 1], 0.1, np.zeros((4, 3))).status == "tracking"  # wrong shape: no prior
