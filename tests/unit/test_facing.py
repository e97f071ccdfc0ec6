"""One camera's left/right repair by the person's facing (server/estimation/facing.py).

The failure it repairs (issue 15, the shared recording's cam03): a person seen from behind, and
the pose model's labels flip to the front-facing reading of the same image (every left/right pair
exchanged) for a few frames, and back, faster than anyone turns.
"""

import numpy as np

from server.estimation.facing import FacingGuard, facing, mirrored_sides
from server.estimation.keypoints import MIRROR
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.synthetic import Camera, render, rotation_y, second_view

FPS = 60.0
FAST = SSGAConfig(agents=100, iterations=300)
# left arm hanging by the side, right arm raised sideways (SPEC §2 angle order, radians)
POSTURE = np.array([[0.0, 0.0, 0.1, 0.05], [0.0, -1.2, -0.1, -0.3]])


def behind() -> Camera:
    """A camera 2 m behind the person (who faces camera 0), looking at their back."""
    r = rotation_y(180.0)
    return Camera(rotation=r, translation=-r @ np.array([0.0, 0.0, 4.0]))


def back_view(frames: int, flipped: range) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints of the person from behind, still, with the labels exchanged in `flipped`; and
    the clean ones."""
    kps = render(np.repeat(POSTURE[None], frames, 0), [behind()], noise_px=1.0, seed=0).keypoints[0]
    clean = kps.copy()
    for i in flipped:
        kps[i] = kps[i][MIRROR]
    return kps, clean


def test_facing_is_positive_towards_the_camera_and_negative_from_behind():
    still = np.repeat(POSTURE[None], 1, 0)
    front = render(still, [Camera()]).keypoints[0, 0]
    back = render(still, [behind()]).keypoints[0, 0]
    side = render(still, [second_view(90.0)]).keypoints[0, 0]
    assert facing(front) > 0.3 and facing(back) < -0.3 and abs(facing(side)) < 0.1
    no_hips = front.copy()
    no_hips[11:13, 2] = 0.0
    assert np.isnan(facing(no_hips))


def test_a_flip_faster_than_a_turn_is_mirrored_back():
    kps, _ = back_view(60, range(20, 32))
    guard = FacingGuard()
    mirrored = [guard.check(facing(k), i / FPS) for i, k in enumerate(kps)]
    assert [i for i, m in enumerate(mirrored) if m] == list(range(20, 32))


def test_one_wrong_frame_at_a_track_start_does_not_set_the_facing():
    # sports2d's demo: a new track's one clear frame labelled the back-view way, then the person
    # faces the camera; trusting that frame mirrored the next second (30 frames) wrongly
    kps, _ = back_view(60, range(1, 60))
    guard = FacingGuard()
    assert not any(guard.check(facing(k), i / FPS) for i, k in enumerate(kps))


def test_side_on_frames_are_left_as_the_model_labels_them():
    # sports2d's demo: after a flip the person turns side-on, where the model labels the near
    # arm right again; keeping the flip's mirror there put it on the wrong side
    front = render(np.repeat(POSTURE[None], 40, 0), [Camera()]).keypoints[0]
    flip = front[:20][:, MIRROR]
    side = render(np.repeat(POSTURE[None], 30, 0), [second_view(90.0)]).keypoints[0]
    guard = FacingGuard()
    mirrored = [guard.check(facing(k), i / FPS) for i, k in enumerate(np.concatenate([front, flip, side]))]
    assert all(mirrored[40:60]) and not any(mirrored[60:])


def test_a_real_turn_is_followed():
    # the person turns from facing the camera to their back to it at 120 degrees a second
    frames = int(1.5 * FPS)
    kps = np.array([render(POSTURE[None], [second_view(120.0 * i / FPS)]).keypoints[0, 0] for i in range(frames)])
    guard = FacingGuard()
    assert not any(guard.check(facing(k), i / FPS) for i, k in enumerate(kps))
    assert facing(kps[0]) > 0.3 and facing(kps[-1]) < -0.3


def test_a_long_stretch_of_the_other_facing_is_taken_as_it_comes():
    # the model may be right and the track's start wrong: past MAX_MIRROR_S the labels are kept
    kps, _ = back_view(150, range(20, 150))
    guard = FacingGuard()
    mirrored = np.array([guard.check(facing(k), i / FPS) for i, k in enumerate(kps)])
    assert mirrored[20:60].all() and not mirrored[100:].any()


def test_mirroring_exchanges_the_labels_and_turns_the_model_depth():
    kp = np.arange(51, dtype=float).reshape(17, 3)
    world = np.arange(51, dtype=float).reshape(17, 3) / 100
    k2, w2 = mirrored_sides(kp, world)
    np.testing.assert_array_equal(k2[5], kp[6])
    np.testing.assert_array_equal(w2[9, :2], world[10, :2])
    assert w2[9, 2] == -world[10, 2]
    assert mirrored_sides(kp, None)[1] is None
    odd = np.zeros((3, 3))
    assert mirrored_sides(kp, odd)[1] is odd  # a malformed landmark array is left for the pipeline to ignore


def test_the_pipeline_keeps_the_arms_on_their_sides_through_a_flip():
    kps, clean = back_view(90, range(40, 55))
    cam = behind()
    config = PipelineConfig(ssga=FAST, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy))
    flipped, unflipped = PersonPipeline(config, seed=1), PersonPipeline(config, seed=1)
    events = [flipped.push(k, i / FPS) for i, k in enumerate(kps)]
    reference = [unflipped.push(k, i / FPS) for i, k in enumerate(clean)]
    # the left arm hangs (elevation ~0), the right one is raised: the flipped frames must agree
    for i in range(40, 55):
        err = np.degrees(np.abs(events[i].angles - reference[i].angles)).max()
        assert err < 10, (i, err)


def test_a_person_with_their_back_to_the_camera_is_told_so():
    # issue 15: back views are where one camera is least sure (an arm in front of the body is
    # hidden by the trunk); the records say so, and the phone asks the player to face it
    kps, _ = back_view(30, range(10, 16))  # the model's flip, mirrored back, is still a back view
    cam = behind()
    config = PipelineConfig(ssga=FAST, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy))
    pipe = PersonPipeline(config, seed=1)
    events = [pipe.push(k, i / FPS) for i, k in enumerate(kps)]
    assert all(e.status == "tracking" and e.problem == "facing_away" for e in events)
    ahead = Camera()
    front = render(np.repeat(POSTURE[None], 30, 0), [ahead], noise_px=1.0, seed=0).keypoints[0]
    pipe = PersonPipeline(PipelineConfig(ssga=FAST, intrinsics=(ahead.fx, ahead.fy, ahead.cx, ahead.cy)), seed=1)
    assert all(pipe.push(k, i / FPS).problem is None for i, k in enumerate(front))
