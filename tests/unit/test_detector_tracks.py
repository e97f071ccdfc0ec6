"""Track hygiene of the detector on scripted model outputs: ghosts, duplicates, left/right swaps,
a person partly behind another. The two ONNX models are replaced by functions that return what a
scene script says (the real models on real footage: test_detector.py)."""

from __future__ import annotations

import numpy as np
import pytest

from server import models
from server.estimation import detector as detector_module
from server.estimation.detection import blazepose
from server.estimation.detector import CONFIRM_FRAMES, Detector

# A person facing the camera, in units of the half height |p1 - p0|, hip centre at the origin,
# y down; the person's left is +x in the image.
_HALF = {
    0: (0, -0.85), 1: (0.02, -0.88), 2: (0.035, -0.88), 3: (0.05, -0.88), 7: (0.07, -0.86),
    9: (0.02, -0.8), 11: (0.2, -0.65), 13: (0.25, -0.35), 15: (0.27, -0.08), 17: (0.28, -0.03),
    19: (0.27, -0.02), 21: (0.25, -0.04), 23: (0.1, 0.0), 25: (0.11, 0.45), 27: (0.11, 0.9),
    29: (0.1, 0.95), 31: (0.13, 0.97),
}  # fmt: skip
TEMPLATE = np.zeros((39, 2))
for _i, (_x, _y) in _HALF.items():
    TEMPLATE[_i] = (_x, _y)
    if _i:
        TEMPLATE[blazepose.MIRROR[_i]] = (-_x, _y)
TEMPLATE[34] = (0, -1.0)


class Body:
    def __init__(self, x, y, half=200.0, mirrored=False, presence=0.99, detected=True, legs=None,
                 arms=1.0):  # fmt: skip
        self.x, self.y, self.half, self.arms = x, y, half, arms
        self.mirrored, self.presence, self.detected = mirrored, presence, detected
        self.legs = legs  # landmarks 23-32 replaced by these (a crop that got only the upper body)

    def landmarks(self, shift=(0.0, 0.0)) -> blazepose.Landmarks:
        t = TEMPLATE.copy()
        t[13:23, 0] *= self.arms  # arms held out sideways
        xy = t * self.half + (self.x, self.y)
        if self.legs is not None:
            xy[23:33] = self.legs
        xy[33:35] += np.asarray(shift) * self.half
        world = np.column_stack([TEMPLATE * 0.85, np.zeros(39)])
        pts = np.column_stack([xy, np.zeros(39), np.full(39, 0.99), np.full(39, 0.99)])
        lm = blazepose.Landmarks(pts, self.presence, world)
        return lm.mirrored() if self.mirrored else lm


class Scene:
    """frames[i] = bodies in frame i; `extra[i]` = (body, shift): a second detection of a body."""

    def __init__(self, frames, extra=None):
        self.frames, self.extra, self.i = frames, extra or {}, -1

    def detect_people(self, _sess, _image, _min_score):
        out = []
        for b in self.frames[self.i]:
            if b.detected:
                out.append(_detection(b.landmarks()))
        if self.i in self.extra:
            body, shift = self.extra[self.i]
            out.append(_detection(body.landmarks(shift)))
        return out

    def landmarks(self, _sess, _image, roi, _refine=False):
        cands = [(b, (0.0, 0.0)) for b in self.frames[self.i]]
        if self.i in self.extra:
            cands.append(self.extra[self.i])
        best = None
        for b, shift in cands:
            lm = b.landmarks(shift)
            d = np.hypot(lm.alignment()[0, 0] - roi.cx, lm.alignment()[0, 1] - roi.cy)
            if d < 0.3 * roi.size and (best is None or d < best[0]):
                best = (d, lm)
        if best is None:
            return blazepose.Landmarks(np.zeros((39, 5)), 0.0, np.zeros((39, 3)))
        return best[1]


def _detection(lm: blazepose.Landmarks) -> blazepose.PersonDetection:
    kps = np.vstack([lm.alignment(), lm.alignment()])
    return blazepose.PersonDetection(0.9, lm.body_box(), kps)


@pytest.fixture
def run(monkeypatch):
    monkeypatch.setattr(models, "model_path", lambda name: name)
    monkeypatch.setattr(blazepose, "session", lambda path, threads: None)

    def go(scene: Scene, **kwargs):
        monkeypatch.setattr(blazepose, "detect_people", scene.detect_people)
        monkeypatch.setattr(blazepose, "landmarks", scene.landmarks)
        det = Detector(**kwargs)
        out = []
        for i in range(len(scene.frames)):
            scene.i = i
            out.append(det.detect(np.zeros((480, 640, 3), np.uint8)))
        return out

    return go


@pytest.mark.parametrize("ghost_frames", [1, CONFIRM_FRAMES - 1])
def test_a_short_lived_ghost_never_gets_an_id(run, ghost_frames):
    person = Body(200, 250)
    ghost = Body(500, 250, presence=0.95)
    frames = [[person] for _ in range(25)]
    for i in range(10, 10 + ghost_frames):  # the person detector runs on frame 10
        frames[i] = [person, ghost]
    out = run(Scene(frames))
    assert {p.id for f in out for p in f} == {0}
    assert all(len(f) <= 1 for f in out)
    assert all(len(f) == 1 for f in out)  # the first person in an empty scene is taken at once


def test_a_newcomer_beside_a_tracked_person_waits_for_confirmation(run):
    first, second = Body(200, 250), Body(500, 250)
    frames = [[first] for _ in range(10)] + [[first, second] for _ in range(10)]
    out = run(Scene(frames))
    counts = [len(f) for f in out]
    assert counts[:10] == [1] * 10
    assert counts[10:] == [1] * (CONFIRM_FRAMES - 1) + [2] * (11 - CONFIRM_FRAMES)
    assert [p.id for p in out[-1]] == [0, 1]


def test_a_person_found_twice_is_one_track(run):
    person = Body(300, 250)
    # The same body found again through a tilted crop: the upper body lands on the person (with
    # left and right exchanged), the legs somewhere beside; the boxes hardly overlap.
    legs = person.landmarks().points[23:33, :2] + (300.0, 0.0)
    twice = Body(300, 250, mirrored=True, legs=legs)
    assert blazepose.iou(person.landmarks().body_box(), twice.landmarks().body_box()) < 0.3
    frames = [[person] for _ in range(20)]
    # the person detector runs every 10 frames while fewer than max_people are tracked
    out = run(Scene(frames, extra={i: (twice, (0.0, 0.6)) for i in range(8, 16)}))
    assert {p.id for f in out for p in f} == {0}
    assert all(len(f) == 1 for f in out[CONFIRM_FRAMES - 1 :])


def test_a_left_right_swap_of_the_model_is_undone(run):
    # swapped for 8 frames after 15 right ones (the majority labelling wins)
    frames = [[Body(300, 250, mirrored=15 <= i < 23)] for i in range(35)]
    out = run(Scene(frames))
    for f in out[CONFIRM_FRAMES - 1 :]:
        (p,) = f
        # facing the camera: the left shoulder (COCO 5) is on the image's right
        assert p.keypoints[5, 0] > p.keypoints[6, 0]
        assert p.world[5, 0] > p.world[6, 0]


def test_a_swapped_start_is_corrected_once_the_model_agrees_longer(run):
    frames = [[Body(300, 250, mirrored=i < 3)] for i in range(20)]
    out = run(Scene(frames))
    right = [f[0].keypoints[5, 0] > f[0].keypoints[6, 0] for f in out]
    # the model's first 3 frames are outvoted 3 frames after it changed its mind (a tie keeps)
    assert right == [False] * 6 + [True] * 14, right


def test_swap_repair_can_be_turned_off(run):
    frames = [[Body(300, 250, mirrored=5 <= i < 12)] for i in range(15)]
    out = run(Scene(frames), repair_swaps=False)
    assert out[6][0].keypoints[5, 0] < out[6][0].keypoints[6, 0]


def test_a_person_partly_behind_another_is_found(run):
    front = Body(300, 250, arms=2.5)
    behind = Body(355, 200, half=150, arms=2.5)  # further away: smaller, higher; boxes overlap
    assert blazepose.iou(front.landmarks().body_box(), behind.landmarks().body_box()) > 0.3
    out = run(Scene([[front, behind] for _ in range(8)]))
    assert [len(f) for f in out[CONFIRM_FRAMES - 1 :]] == [2] * (9 - CONFIRM_FRAMES)


def test_world_landmarks_reach_the_stream(run):
    out = run(Scene([[Body(300, 250)] for _ in range(CONFIRM_FRAMES)]))
    msg = out[-1][0].to_protocol()
    world = np.array(msg.world)
    assert world.shape == (17, 3)
    assert np.allclose(world[11:13].mean(0), 0, atol=1e-3)  # hip midpoint at the origin
    assert world[5, 1] < world[11, 1]  # shoulders above the hips (y down)


def test_confirm_frames_is_validated():
    with pytest.raises(ValueError, match="confirm_frames"):
        Detector(confirm_frames=0)


def test_mirror_is_an_involution():
    assert np.array_equal(blazepose.MIRROR[blazepose.MIRROR], np.arange(39))
    assert detector_module.SWAP_JOINTS.size == 12


def test_heatmap_refinement_moves_landmarks_to_a_confident_peak_only():
    pts = np.zeros((39, 5))
    pts[:33, :2] = (100.0, 100.0)  # crop pixels: heatmap cell (25, 25) of 64
    heat = np.full((64, 64, 39), -10.0)
    heat[27, 26, 0] = 10.0  # landmark 0: a confident peak two rows down, one column right
    heat[26, 25, 1] = -0.5  # landmark 1: a weak peak (confidence 0.38 < 0.5): left alone
    blazepose.refine_from_heatmap(pts, heat)
    np.testing.assert_allclose(pts[0, :2], np.array([26, 27]) * 4.0, atol=0.05)
    np.testing.assert_allclose(pts[1, :2], (100.0, 100.0))
