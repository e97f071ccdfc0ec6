"""Left/right labels repaired across calibrated cameras (multiview.sides), on synthetic ground
truth: a known body seen by calibrated cameras, its labels exchanged in some frames of one view."""

import numpy as np

from server.estimation.multiview.rig import Camera, look_at
from server.estimation.multiview.sides import SideRepair, cross_view_flips, fundamental, mirrored, pair_vote

K = np.array([[1000.0, 0, 960], [0, 1000.0, 540], [0, 0, 1]])
# COCO-17 joints of a person standing at the origin (metres, world y down), facing -z, left = +x;
# the left arm raised forward so that the two sides differ.
BODY = np.array([
    [0.0, -1.62, -0.08],  # nose
    [0.03, -1.66, -0.06], [-0.03, -1.66, -0.06],  # eyes
    [0.07, -1.64, 0.0], [-0.07, -1.64, 0.0],  # ears
    [0.19, -1.42, 0.0], [-0.19, -1.42, 0.0],  # shoulders
    [0.22, -1.30, -0.25], [-0.24, -1.13, 0.02],  # elbows
    [0.22, -1.25, -0.50], [-0.26, -0.88, 0.0],  # wrists
    [0.11, -0.92, 0.0], [-0.11, -0.92, 0.0],  # hips
    [0.12, -0.48, -0.03], [-0.12, -0.48, 0.02],  # knees
    [0.12, -0.05, 0.02], [-0.12, -0.05, 0.0],  # ankles
])  # fmt: skip


def ring(azimuths: tuple[float, ...], radius: float = 4.0) -> dict[str, Camera]:
    """Cameras on a circle around the person, 1 m high, looking at the hips (azimuth 0: in front)."""
    cams = {}
    for i, az in enumerate(azimuths):
        a = np.radians(az)
        centre = np.array([radius * np.sin(a), -1.0, -radius * np.cos(a)])
        cams[f"cam{i}"] = look_at(K, 1920, 1080, centre, np.array([0.0, -0.9, 0.0]))
    return cams


def seen(cam: Camera, body: np.ndarray, rng: np.random.Generator, noise: float = 1.0) -> np.ndarray:
    xy = cam.project(body) + rng.normal(0, noise, (len(body), 2))
    return np.column_stack([xy, np.full(len(body), 0.9)])


FRONT = ring((0.0, 60.0, -50.0, 150.0))


def test_the_views_majority_restores_the_labels_of_a_swapped_view():
    rng = np.random.default_rng(0)
    repair = SideRepair(FRONT)
    swapped = {3, 4, 5, 11, 12}
    for f in range(15):
        body = BODY + [0.01 * f, 0, 0.005 * f]  # walking slowly
        frame = {c: [(7, seen(cam, body, rng))] for c, cam in FRONT.items()}
        if f in swapped:
            frame["cam2"] = [(7, mirrored(frame["cam2"][0][1]))]
        flips = repair.repair(frame)
        assert flips == {c: [c == "cam2" and f in swapped] for c in FRONT}, f
    assert repair.repaired == len(swapped)


def test_two_views_that_disagree_cannot_say_which_is_wrong():
    rng = np.random.default_rng(1)
    two = {c: FRONT[c] for c in ("cam0", "cam1")}
    people = {"cam0": [seen(two["cam0"], BODY, rng)], "cam1": [mirrored(seen(two["cam1"], BODY, rng))]}
    assert pair_vote(fundamental(two["cam0"], two["cam1"]), people["cam0"][0], people["cam1"][0])[1] is False
    assert cross_view_flips(two, people) == {("cam0", 0): None, ("cam1", 0): None}


def test_a_profile_view_is_not_flipped_either_way():
    """Arms hanging, seen from 10 m along the shoulders: left and right fall within the noise of
    each other, so the side view's labels are a guess the other views cannot check."""
    rng = np.random.default_rng(2)
    body = BODY.copy()
    body[[7, 9]] = body[[8, 10]] * [-1, 1, 1]  # the left arm hangs like the right
    cams = {**FRONT, "side": ring((90.0,), radius=10.0)["cam0"]}
    side = seen(cams["side"], body, rng)
    others = {c: [seen(cam, body, rng)] for c, cam in FRONT.items()}
    for labels in (side, mirrored(side)):
        people = {**others, "side": [labels]}
        for c in FRONT:  # too close to tell: no vote
            assert pair_vote(fundamental(cams[c], cams["side"]), people[c][0], labels)[1] is None
        flips = cross_view_flips(cams, people)
        assert flips[("side", 0)] is None
        assert not any(flips.values())


def test_only_the_swapped_person_of_two_is_flipped():
    rng = np.random.default_rng(3)
    other = BODY + [1.2, 0, 0.8]
    people = {c: [seen(cam, BODY, rng), seen(cam, other, rng)] for c, cam in FRONT.items()}
    people["cam1"] = [people["cam1"][1], mirrored(people["cam1"][0])]  # other order, first person swapped
    flips = cross_view_flips(FRONT, people)
    assert {n for n, f in flips.items() if f} == {("cam1", 1)}
    assert all(f is False for n, f in flips.items() if n != ("cam1", 1))


def test_frames_the_views_cannot_decide_continue_the_tracks_repair():
    """cam2 swapped from frame 2 on; in frames 4-6 only cam2 and cam0 see the person (one vote
    cannot decide): the track keeps its repair instead of flickering back."""
    rng = np.random.default_rng(4)
    repair = SideRepair(FRONT)
    out = []
    for f in range(9):
        body = BODY + [0.01 * f, 0, 0]
        frame = {c: [(1, seen(cam, body, rng))] for c, cam in FRONT.items()}
        if f >= 2:
            frame["cam2"] = [(1, mirrored(frame["cam2"][0][1]))]
        if 4 <= f <= 6:
            frame["cam1"] = frame["cam3"] = []
        out.append(repair.repair(frame)["cam2"][0])
    assert out == [False, False] + [True] * 7


def test_missing_joints_and_empty_views_do_not_crash():
    rng = np.random.default_rng(5)
    people = {c: [seen(cam, BODY, rng)] for c, cam in FRONT.items()}
    people["cam0"][0][[5, 7, 9, 11], :2] = np.nan  # left side missing
    people["cam1"][0][:, 2] = 0.1  # nothing confident
    people["cam2"] = []
    people["cam3"] = [np.full((17, 3), np.nan)]
    people["unknown camera"] = [seen(FRONT["cam0"], BODY, rng)]
    flips = cross_view_flips(FRONT, people)
    assert not any(flips.values())
    repair = SideRepair(FRONT)
    for _ in range(2):
        out = repair.repair({c: [(None, kp) for kp in ps] for c, ps in people.items() if c in FRONT})
        assert out == {"cam0": [False], "cam1": [False], "cam2": [], "cam3": [False]}


def test_one_mislabelled_joint_pair_does_not_flip_a_view():
    """Only the wrists exchanged in one view (the model confused one pair): the other side
    joints still agree as labelled, so the view is not flipped."""
    rng = np.random.default_rng(6)
    people = {c: [seen(cam, BODY, rng)] for c, cam in FRONT.items()}
    people["cam1"][0][[9, 10]] = people["cam1"][0][[10, 9]]
    assert cross_view_flips(FRONT, people) == {(c, 0): False for c in FRONT}


def test_eight_people_a_view_are_matched_without_trying_every_assignment():
    """A room of eight (the old exhaustive matching tried 8!² assignments per camera pair); the
    one swapped person of one view is the one flipped."""
    rng = np.random.default_rng(7)
    spots = [(x, z) for x in (-1.5, -0.5, 0.5, 1.5) for z in (-0.6, 0.9)]
    bodies = [BODY + [x, 0, z] for x, z in spots]
    people = {c: [seen(cam, b, rng) for b in bodies] for c, cam in FRONT.items()}
    people["cam3"] = people["cam3"][::-1]
    people["cam3"][2] = mirrored(people["cam3"][2])
    flips = cross_view_flips(FRONT, people)
    assert {n for n, f in flips.items() if f} == {("cam3", 2)}
