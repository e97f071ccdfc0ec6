"""The detector on real footage: right number of people, plausible joints, tracking, blank frames.

Videos are read from ../shared/data (docs/models.md cites them): sports2d/demo.mp4 has one person
for its first ~70 frames; the pose2sim cameras see two people (cam03 sees one of them from behind
and is left out).
"""

from __future__ import annotations

import os
from functools import cache
from pathlib import Path

import cv2
import numpy as np
import pytest

from server import models
from server.estimation.detector import Detector
from server.estimation.keypoints import JOINT
from server.protocol.stream import keypoint_problem

# ../shared/data next to the repository, or TAISO_SHARED_DATA (a clone or worktree elsewhere)
DATA = Path(os.environ.get("TAISO_SHARED_DATA") or Path(__file__).resolve().parents[2].parent / "shared" / "data")
DEMO = DATA / "sports2d" / "demo.mp4"
TWO_PEOPLE = [DATA / "pose2sim_multiperson" / "videos" / f"cam0{c}.mp4" for c in (1, 2, 4)]


@pytest.fixture(scope="module", autouse=True)
def built_models():
    try:
        models.model_path(models.DETECTOR_FILE)
    except models.ModelsMissing as exc:
        pytest.fail(f"{exc} (scripts/setup builds them)")


@cache
def frames(path: Path, count: int, step: int = 1) -> tuple[np.ndarray, ...]:
    if not path.is_file():
        pytest.fail(f"test video {path} is missing (../shared/data)")
    cap = cv2.VideoCapture(str(path))
    out, i = [], 0
    while len(out) < count:
        ok, frame = cap.read()
        if not ok:
            break
        if i % step == 0:
            out.append(frame)
        i += 1
    cap.release()
    return tuple(out)


def assert_plausible(kp: np.ndarray, shape: tuple[int, ...]) -> None:
    """Upright person: shoulders above hips above ankles, nose above hips, inside the frame."""
    assert kp.shape == (17, 3)
    assert np.all((kp[:, 2] >= 0) & (kp[:, 2] <= 1))
    h, w = shape[:2]
    confident = kp[kp[:, 2] > 0.5]
    assert len(confident) >= 12
    assert np.all((confident[:, 0] > -0.05 * w) & (confident[:, 0] < 1.05 * w))
    assert np.all((confident[:, 1] > -0.05 * h) & (confident[:, 1] < 1.05 * h))
    mid = {part: kp[[JOINT[f"left_{part}"], JOINT[f"right_{part}"]], :2].mean(0)
           for part in ("shoulder", "hip", "ankle")}  # fmt: skip
    assert mid["shoulder"][1] < mid["hip"][1] < mid["ankle"][1]
    assert kp[JOINT["nose"], 1] < mid["hip"][1]
    torso = np.linalg.norm(mid["shoulder"] - mid["hip"])
    assert 0.03 * h < torso < 0.6 * h


def test_one_person_tracked_through_the_demo_video():
    video = frames(DEMO, 25, step=2)  # the first 1.7 s: one person on a roof, backlit
    det = Detector(model="full")
    results = [det.detect(f) for f in video]
    counts = [len(r) for r in results]
    assert max(counts) == 1
    assert sum(counts) >= 0.9 * len(video)
    ids = {p.id for r in results for p in r}
    assert len(ids) == 1, "the one person should keep one track id"
    for r in results:
        for p in r:
            assert_plausible(p.keypoints, video[0].shape)
    # The person stands on the roof in the upper half of the 1768x994 frame.
    hips = np.array([r[0].keypoints[11:13, :2].mean(0) for r in results if r])
    assert np.all((hips[:, 0] > 500) & (hips[:, 0] < 800) & (hips[:, 1] < 500))
    assert det.detector_runs < len(video) / 2, "tracking should skip the person detector"


@pytest.mark.parametrize("video", TWO_PEOPLE, ids=lambda p: p.stem)
def test_two_people_found_and_kept_apart(video):
    clip = frames(video, 20, step=3)
    det = Detector(model="full")
    results = [det.detect(f) for f in clip]
    assert all(len(r) == 2 for r in results), [len(r) for r in results]
    assert all([p.id for p in r] == [0, 1] for r in results), "ids should stay the same"
    for r in results:
        for p in r:
            assert_plausible(p.keypoints, clip[0].shape)
            assert keypoint_problem(p.to_protocol()) is None
        hip_a, hip_b = (p.keypoints[11:13, :2].mean(0) for p in r)
        assert np.linalg.norm(hip_a - hip_b) > 150, "two different people, not one found twice"


def test_the_sports2d_clip_gives_one_track_per_person_and_no_ghosts():
    # Two people: a man on a roof who jumps down (his track is lost in the jump and found again
    # below), a woman who walks through. The detector before track confirmation and joint-based
    # merging gave 5 ids here, two of them 1- and 3-frame duplicates.
    clip = frames(DEMO, 230)
    det = Detector(model="full")
    life: dict[int, int] = {}
    for f in clip:
        for p in det.detect(f):
            life[p.id] = life.get(p.id, 0) + 1
    assert len(life) <= 3, life
    assert min(life.values()) >= 10, life


def test_world_landmarks_on_real_frames():
    people = Detector(model="full").detect(frames(TWO_PEOPLE[0], 1)[0])
    assert len(people) == 2
    for p in people:
        w = p.world
        assert w.shape == (17, 3) and np.isfinite(w).all()
        np.testing.assert_allclose(w[11:13].mean(0), 0, atol=1e-9)  # hip midpoint at the origin
        shoulders, ankles = w[5:7].mean(0), w[15:17].mean(0)
        assert -0.7 < shoulders[1] < -0.3, "shoulders 0.3-0.7 m above the hips (y down)"
        assert 0.4 < ankles[1] < 1.1, "ankles 0.4-1.1 m below the hips (0.58 measured on cam01)"
        assert 0.2 < np.linalg.norm(w[5] - w[6]) < 0.55, "shoulder width in metres"
        assert len(p.to_protocol().world) == 17


def test_heatmap_refinement_loads_the_model_with_the_heatmap_and_moves_landmarks_a_little():
    """The default model has no heatmap output (it would be computed for nothing); refinement
    loads the file that has one and moves real landmarks, but not far (median under 10 % of the
    torso; 7 % on this frame)."""
    frame = frames(TWO_PEOPLE[0], 1)[0]
    plain, refined = Detector(model="full"), Detector(model="full", refine_landmarks=True)
    assert "Identity_3" not in [o.name for o in plain._landmarker.get_outputs()]
    assert "Identity_3" in [o.name for o in refined._landmarker.get_outputs()]
    a, b = plain.detect(frame), refined.detect(frame)
    assert len(a) == len(b) == 2
    for p in a:
        q = min(b, key=lambda q: np.linalg.norm(q.keypoints[11:13, :2].mean(0) - p.keypoints[11:13, :2].mean(0)))
        moved = np.linalg.norm(p.keypoints[:, :2] - q.keypoints[:, :2], axis=1)
        torso = np.linalg.norm(p.keypoints[5:7, :2].mean(0) - p.keypoints[11:13, :2].mean(0))
        assert moved.max() > 0 and np.median(moved) < 0.1 * torso


def test_models_agree_on_real_frames():
    frame = frames(TWO_PEOPLE[0], 1)[0]
    found = {m: Detector(model=m).detect(frame) for m in ("lite", "full", "heavy")}
    assert all(len(people) == 2 for people in found.values())
    torso = np.linalg.norm(found["heavy"][0].keypoints[5, :2] - found["heavy"][0].keypoints[11, :2])
    for m in ("lite", "full"):
        for a, b in zip(found[m], found["heavy"], strict=True):
            err = np.linalg.norm(a.keypoints[:, :2] - b.keypoints[:, :2], axis=1)
            assert np.median(err) < 0.15 * torso, f"{m} far from heavy: {np.median(err):.1f} px"


def test_tracking_follows_without_the_detector_and_reset_forgets():
    clip = frames(TWO_PEOPLE[1], 12)
    det = Detector(max_people=2)
    for f in clip:
        assert len(det.detect(f)) == 2
    assert det.detector_runs == 1  # both people tracked from the first frame on
    det.reset()
    assert [p.id for p in det.detect(clip[0])] == [0, 1]
    assert det.detector_runs == 1
    # A frame of another size: the crops no longer apply, so the detector runs again.
    half = cv2.resize(clip[1], (clip[1].shape[1] // 2, clip[1].shape[0] // 2))
    assert len(det.detect(half)) == 2
    assert det.detector_runs == 2


def test_max_people_caps_the_result():
    frame = frames(TWO_PEOPLE[2], 1)[0]
    people = Detector(max_people=1).detect(frame)
    assert len(people) == 1


@pytest.mark.parametrize("value", [0, 128, 255])
def test_blank_and_grey_frames_have_nobody(value):
    det = Detector()
    for shape in [(480, 640, 3), (720, 1280), (1, 1, 3)]:
        assert det.detect(np.full(shape, value, dtype=np.uint8)) == []
    one_pixel = cv2.imencode(".jpg", np.full((1, 1, 3), value, np.uint8))[1].tobytes()
    assert det.detect(one_pixel) == []


def test_greyscale_and_bgra_frames_are_accepted():
    frame = frames(TWO_PEOPLE[0], 1)[0]
    grey = Detector().detect(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
    assert grey, "a greyscale camera frame still shows people"  # (1 of 2 without colour)
    assert_plausible(grey[0].keypoints, frame.shape)
    bgra = cv2.cvtColor(frame, cv2.COLOR_BGR2BGRA)
    assert len(Detector().detect(bgra)) == 2


def test_jpeg_bytes_give_the_same_people_as_the_array():
    frame = frames(TWO_PEOPLE[0], 1)[0]
    ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert ok
    from_array = Detector().detect(cv2.imdecode(jpeg, cv2.IMREAD_COLOR))
    from_bytes = Detector().detect(jpeg.tobytes())
    assert len(from_bytes) == 2
    for a, b in zip(from_array, from_bytes, strict=True):
        np.testing.assert_allclose(a.keypoints, b.keypoints, atol=1e-6)


def test_constructor_rejects_bad_settings():
    with pytest.raises(ValueError, match="unknown model"):
        Detector(model="huge")
    with pytest.raises(ValueError, match="at least 1"):
        Detector(threads=0)


def test_missing_models_say_how_to_build_them(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    with pytest.raises(models.ModelsMissing, match="taiso models build"):
        Detector()
