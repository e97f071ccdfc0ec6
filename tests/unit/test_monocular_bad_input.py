"""Bad input for one camera without a T-pose (issue 15): each case gives angles or a documented
status (docs/estimate-output.md), never silence and never an exception."""

from dataclasses import dataclass

import numpy as np

from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.stream_estimation import StreamEstimator
from server.estimation.synthetic import Body, Camera, render, to_stream
from server.estimation.templates import load_template

FAST = SSGAConfig(agents=60, iterations=150)
CAM = Camera()
K = (CAM.fx, CAM.fy, CAM.cx, CAM.cy)
STATUSES = {"tracking", "calibrating", "no_person", "bad_input"}


def pipeline():
    return PersonPipeline(PipelineConfig(ssga=FAST, intrinsics=K), seed=0)


def feed(pipe, kps):
    return [pipe.push(k, i / 30) for i, k in enumerate(kps)]


def test_an_arm_that_never_straightens_is_tracked():
    motion = load_template("pose3").angles.copy()  # upper arms out, forearms up, the elbows wave
    motion[:, :, 3] = np.clip(motion[:, :, 3] + np.sign(motion[:, :, 3]) * 0.6, -2.3, 2.3)  # never < 63°
    r = render(motion, [CAM], noise_px=2.0, seed=1)
    events = feed(pipeline(), r.keypoints[0])
    assert all(e.status == "tracking" and np.isfinite(e.angles).all() for e in events)
    assert {e.body_source for e in events} == {"stream"}


@dataclass(frozen=True)
class Scaled(Body):
    """The synthetic body scaled as a whole (a child, a very tall person)."""

    scale: float = 1.0

    def still_joints(self) -> dict[str, np.ndarray]:
        return {name: self.scale * p for name, p in super().still_joints().items()}


def test_child_sized_and_very_tall_people_get_lengths_in_proportion():
    motion = load_template("arms_up").angles
    lengths = {}
    for scale in (0.6, 1.25):
        body = Scaled(shoulder_width=0.38 * scale, upper_arm=0.30 * scale, forearm=0.25 * scale, scale=scale)
        r = render(motion, [CAM], body=body, noise_px=2.0, seed=2)
        pipe = pipeline()
        events = feed(pipe, r.keypoints[0])
        assert all(e.status == "tracking" for e in events)
        lengths[scale] = pipe.lengths.upper_arm[0] / (body.upper_arm * CAM.fx / 2.0)
    assert all(0.85 < v < 1.15 for v in lengths.values()), lengths


@dataclass(frozen=True)
class Seated(Body):
    """Sitting on a chair: hips 0.45 m below the shoulders, knees forward, feet on the floor."""

    def still_joints(self) -> dict[str, np.ndarray]:
        joints = super().still_joints()
        for side, x in (("left", 0.15), ("right", -0.15)):
            joints[f"{side}_hip"] = np.array([x, 0.45, 0.05])
            joints[f"{side}_knee"] = np.array([x, 0.5, -0.4])
            joints[f"{side}_ankle"] = np.array([x, 0.95, -0.45])
        return joints


def test_a_seated_person_with_or_without_visible_hips_is_tracked():
    r = render(load_template("arms_forward").angles, [CAM], body=Seated(), noise_px=2.0, seed=3)
    assert all(e.status == "tracking" for e in feed(pipeline(), r.keypoints[0]))
    hidden = r.keypoints[0].copy()
    hidden[:, 11:, 2] = 0.0  # a table hides everything below the waist
    assert all(e.status == "tracking" for e in feed(pipeline(), hidden))


def test_walking_in_and_out_of_view_is_no_person_then_tracking_again():
    r = render(load_template("arms_side").angles[:90], [CAM], noise_px=2.0, seed=4)
    kps = r.keypoints[0].copy()
    kps[:15, :, 2] = 0.0  # not there yet
    kps[15:25, [5, 7, 9, 11, 13, 15], 2] = 0.0  # half in view: only the right side is seen
    kps[50:65, :, 2] = 0.0  # out of view for half a second
    events = feed(pipeline(), kps)
    assert {e.status for e in events[:15]} == {"no_person"} and events[0].problem == "no_shoulders"
    assert all(e.status == "tracking" for e in events[15:50])
    assert {e.status for e in events[50:65]} == {"no_person"}
    assert all(e.status == "tracking" and np.isfinite(e.angles).all() for e in events[65:])


def test_a_second_person_passing_behind_gets_their_own_track():
    front = render(load_template("arms_up").angles, [CAM], noise_px=2.0, seed=5)
    behind = render(load_template("pose2").angles[: len(front.keypoints[0])], [CAM], noise_px=2.0, seed=6,
                    position=(0.6, 0.0, 4.0))  # fmt: skip
    behind.keypoints[0, :20, :, 2] = 0.0  # walks in after 20 frames ...
    behind.keypoints[0, 60:, :, 2] = 0.0  # ... and out after 60
    header, frames = to_stream([front, behind], [CAM])
    est = StreamEstimator(header)
    est.options.ssga = FAST
    records = [r for line in frames for r in est.frame(line)]
    assert {r["status"] for r in records} <= STATUSES
    mine = [r for r in records if r["person"] == 0]
    assert all(r["status"] == "tracking" for r in mine)
    passer = [r for r in records if r["person"] == 1]
    assert {r["status"] for r in passer[20:60]} == {"tracking"}
    assert {r["status"] for r in passer[60:]} == {"no_person"}


def test_an_arm_the_detector_is_unsure_of_is_still_tracked():
    """BlazePose gives a partly hidden or blurred arm a visibility of 0.2-0.3. Fitting it beats
    holding its angles on the shared recording (issue 15, round 4: flexion 16.2 -> 15.9 deg,
    elevation 8.5 -> 8.3 deg, seeds 0-2), so the one-camera gate is 0.2."""
    motion = load_template("arms_up").angles
    r = render(motion, [CAM], noise_px=2.0, seed=3)
    kps = r.keypoints[0].copy()
    kps[:, [7, 9], 2] = 0.25  # left elbow and wrist
    events = feed(pipeline(), kps)
    assert all(e.status == "tracking" for e in events)
    raise_error = np.degrees(np.abs(np.array([e.angles[0, 2] for e in events]) - motion[:, 0, 2]))
    assert raise_error.mean() < 10.0, raise_error.mean()  # held at the start posture: 100 deg
