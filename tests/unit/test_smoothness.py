"""The SSGA fitness's frame-to-frame smoothness term (issue 15): what it costs, when it applies,
and that it steadies a held arm seen with noise."""

import numpy as np

from server.estimation.arm_observation import ArmObservation, fitness
from server.estimation.arm_tracker import ArmTracker
from server.estimation.calibration import BodyCalibration
from server.estimation.keypoints import Keypoints2D
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.synthetic import Body, Camera, render
from server.estimation.templates import load_template

L1, L2 = 100.0, 80.0


def blind_lane(previous: np.ndarray, ok: float) -> ArmObservation:
    """One left arm with both joints masked: only the priors speak."""
    obs = ArmObservation.orthographic(np.zeros((1, 2, 2)), np.zeros((1, 2)), np.array([[L1, L2]]),
                                      np.array([0]), np.zeros((1, 2)))  # fmt: skip
    obs.previous, obs.previous_ok = previous[None], np.array([ok])
    return obs


def test_the_term_is_the_weighted_squared_angle_change_in_pixels_of_arm():
    previous = np.array([0.2, -0.1, 1.0, 0.5])
    delta = np.array([0.05, 0.1, -0.2, 0.03])
    w = 0.01
    cands = np.stack([previous, previous + delta])[None]
    prior = (0.0, 0.0, 0.0, 0.0, w)
    f = fitness(cands, blind_lane(previous, 1.0), prior)[0]
    assert f[0] == 0.0
    np.testing.assert_allclose(f[1], w * (L1 + L2) ** 2 * (delta**2).sum(), rtol=1e-12)
    np.testing.assert_allclose(fitness(cands, blind_lane(previous, 2.0), prior)[0, 1], 2 * f[1], rtol=1e-12)
    assert fitness(cands, blind_lane(previous, 0.0), prior)[0, 1] == 0.0  # no previous frame: no term
    assert fitness(cands, blind_lane(previous, 1.0), (0.0,) * 5)[0, 1] == 0.0  # weight 0: off


class Recorder:
    """An optimiser that records what it is given and returns the previous estimate + 0.1."""

    evaluations_per_frame = 1

    def __init__(self):
        self.seen: list[ArmObservation] = []
        self.best = np.zeros((2, 4))

    def solve(self, obs, guide=None, active=None):
        self.seen.append(obs)
        self.best = self.best + 0.1
        return self.best.copy()

    def reset(self, lanes=None):
        pass

    def start_near(self, angles, lanes):
        pass


def test_the_tracker_gives_the_previous_estimate_weighted_by_the_frame_rate():
    kp = np.zeros((17, 3))
    kp[[5, 6, 7, 8, 9, 10], :2] = [[300, 200], [200, 200], [310, 300], [190, 300], [320, 380], [180, 380]]
    kp[:, 2] = 1.0
    k = Keypoints2D.from_triples(kp)
    k = Keypoints2D(k.xy[None], k.confidence[None], k.visible[None])
    calib = [BodyCalibration(np.array([L1, L1]), np.array([L2, L2]), 100.0, 30)]
    opt = Recorder()
    tracker = ArmTracker(1, opt, start=None)
    tracker.step(k, calib)
    assert not opt.seen[-1].previous_ok.any()  # the first frame has no previous one
    tracker.step(k, calib, dt=1 / 60)
    np.testing.assert_allclose(opt.seen[-1].previous, np.full((2, 4), 0.1))
    np.testing.assert_allclose(opt.seen[-1].previous_ok, [2.0, 2.0])  # 60 frames/s: twice 30's weight
    tracker.step(k, calib, dt=1 / 15)
    np.testing.assert_allclose(opt.seen[-1].previous_ok, [0.5, 0.5])
    tracker.step(k, calib, dt=2.0)  # after a long gap the arm may be anywhere
    assert not opt.seen[-1].previous_ok.any()
    tracker.restart()
    tracker.step(k, calib, dt=1 / 30)
    assert not opt.seen[-1].previous_ok.any()


def test_smoothness_steadies_a_held_arm_seen_with_noise():
    cam = Camera()
    held = np.tile(load_template("arms_side").held, (60, 1, 1))
    r = render(held, [cam], noise_px=4.0, seed=3)
    px = cam.fx / 2.0
    out = {}
    for w in (0.0, 0.05):
        cfg = SSGAConfig(agents=100, iterations=250, smoothness=w)
        pipe = PersonPipeline(PipelineConfig(ssga=cfg, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy)), seed=0,
                              body=Body().measures())  # fmt: skip
        est = np.array([pipe.push(k, i / 30).joints3d for i, k in enumerate(r.keypoints[0])])[15:] / px
        wrist = est[:, :, 2] - est[:, :, 0]
        truth = (r.arms_world[:, :, 2] - r.arms_world[:, :, 0])[15:]
        out[w] = (np.median(np.linalg.norm(np.diff(wrist, axis=0), axis=-1)),
                  np.median(np.linalg.norm(wrist - truth, axis=-1)))  # fmt: skip
    (jitter0, err0), (jitter, err) = out[0.0], out[0.05]
    assert jitter < 0.6 * jitter0, out
    assert err < max(1.2 * err0, 0.05 * Body().arm_length), out
