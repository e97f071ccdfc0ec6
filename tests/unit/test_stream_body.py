"""Limb lengths from the stream for a person whose distance to the camera changes (issue 15): the
lengths follow the person's scale frame by frame instead of averaging over the walk."""

import numpy as np

from server.estimation.keypoints import Keypoints2D
from server.estimation.stream_body import StreamBody
from server.estimation.synthetic import Body, Camera, render
from server.estimation.templates import load_template

CAM = Camera()
BODY = Body()


def walk(near: float, far: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints (T, 17, 3) of arms swung sideways and up while walking from `far` to `near`
    metres, and each frame's shoulder depth."""
    motion = np.concatenate([load_template("arms_side").angles, load_template("arms_up").angles] * 2)
    depth = np.linspace(far, near, len(motion))
    kps = [render(motion[i : i + 1], [CAM], position=(0.0, 0.0, z), noise_px=2.0, seed=seed + i).keypoints[0, 0]
           for i, z in enumerate(depth)]  # fmt: skip
    return np.array(kps), depth


def lengths_per_frame(kps: np.ndarray) -> list:
    body = StreamBody(BODY.measures())
    return [body.push(Keypoints2D.from_triples(k)) for k in kps]


def test_limb_lengths_follow_a_person_walking_towards_the_camera():
    kps, depth = walk(near=1.6, far=4.0)
    got = lengths_per_frame(kps)
    px = CAM.fx / depth  # pixels per metre at the shoulders' depth, frame by frame
    upper = np.array([g.upper_arm[0] for g in got]) / (BODY.upper_arm * px)
    fore = np.array([g.forearm[0] for g in got]) / (BODY.forearm * px)
    width = np.array([g.shoulder_width for g in got]) / (BODY.shoulder_width * px)
    later = slice(30, None)  # after the first second
    for name, ratio in (("upper arm", upper), ("forearm", fore), ("shoulder width", width)):
        # the same length in metres all along the walk (within 10 %: a window whose scales vary
        # less than STEADY_SPREAD is taken as one distance), and that length right within 12 %
        # (the synthetic body's torso is longer than the population's proportions say)
        assert np.abs(ratio[later] / np.median(ratio[later]) - 1).max() < 0.10, (name, ratio.min(), ratio.max())
        assert abs(np.median(ratio[later]) - 1) < 0.12, (name, np.median(ratio[later]))


def test_limb_lengths_follow_a_person_walking_away():
    kps, depth = walk(near=1.8, far=3.6, seed=100)
    got = lengths_per_frame(kps[::-1])
    upper = np.array([g.upper_arm[0] for g in got]) / (BODY.upper_arm * CAM.fx / depth[::-1])
    assert np.abs(upper[30:] / np.median(upper[30:]) - 1).max() < 0.10, (upper[30:].min(), upper[30:].max())


def test_a_person_who_stays_put_gets_the_windows_scale():
    """In place, a trunk keypoint that moves with the arms (as a real detector's shoulders do)
    must not move the limbs: the window's scale is used for every frame."""
    kps, depth = walk(near=2.5, far=2.5, seed=11)
    raised = np.arange(len(kps)) % 60 >= 30
    kps[raised, 5:7, 1] -= 12.0  # shoulders drawn 12 px higher half the time (~7 % of the torso)
    got = lengths_per_frame(kps)
    upper = np.array([g.upper_arm[0] for g in got])[60:]
    assert np.abs(upper / np.median(upper) - 1).max() < 0.03


def test_one_trunk_cue_alone_keeps_the_scale_of_the_pair():
    """Hips hidden for a while (e.g. behind a table): the shoulder width alone carries the scale,
    at the level the two cues had together, so the lengths do not jump."""
    kps, depth = walk(near=2.5, far=2.5, seed=7)
    kps[90:150, [11, 12], 2] = 0.0
    got = lengths_per_frame(kps)
    upper = np.array([g.upper_arm[0] for g in got])
    assert np.abs(upper[90:150] / np.median(upper[60:90]) - 1).max() < 0.05
