"""Camera frames -> people -> COCO-17 keypoints, with BlazePose on onnxruntime (offline).

Public API (one `Detector` per camera stream, since it tracks people between that stream's frames)::

    det = Detector(model="full", threads=1)        # "lite" | "full" | "heavy"
    people = det.detect(jpeg_bytes)                # or a BGR / grey / BGRA uint8 array
    for p in people:
        p.id          # track id, stable while the person stays tracked in this stream
        p.keypoints   # (17, 3) float: [x, y, confidence] in original-frame pixels, COCO-17 order
        p.world       # (17, 3) the pose model's 3D landmarks, metres, hip-centred, camera axes
        p.score       # pose-presence probability of the landmark model
        p.to_protocol()  # -> server.protocol.stream.PersonKeypoints
    det.reset()                                    # forget the tracks (new scene or camera)

Per frame: every tracked person's crop (from the previous frame's landmarks 33/34) goes straight
to the landmark model, so the person detector is skipped while people are tracked; it runs when
nobody is tracked, when a track was lost, and every `detect_every` frames while fewer than
`max_people` are tracked (to pick up newcomers). A track ends when the landmark model's presence
falls below `min_presence`.

Track hygiene (docs/models.md, "Tracks"): a new track beside people already tracked is confirmed,
and gets an id and appears in the output, only after `confirm_frames` consecutive frames (a
one-frame ghost never shows; the first people found in an empty scene are taken at once); two
tracks on one person (same alignment points, or most joints together, also mirrored) are merged,
the older kept; a left/right swap of the landmark model (every left/right pair exchanged from one
frame to the next, far faster than anyone turns) flips the track between two labellings, and the
output follows the one the model gave in most of the track's frames so far (a swapped start,
or a swapped stretch while a person turns, is shorter than the rest).

Bad input raises `FrameError` (with a message `code`) before any inference: see
`detection.frames` for the size limit (read from the JPEG header before decoding). A blank or
grey frame gives an empty list. Models come from `taiso models build` (server.models);
a missing model raises `ModelsMissing` at construction, never a download. A `Detector` holds
one stream's tracks: use one per stream and call it from one thread at a time (the onnxruntime
sessions underneath are shared by all detectors). A frame of another size drops the tracks.

`threads` is onnxruntime's intra-op thread count per stream (default 1: the server runs one
stream per core; see docs/models.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server import models
from server.estimation.detection import blazepose
from server.estimation.detection.frames import FrameError, as_bgr
from server.protocol.stream import PersonKeypoints

__all__ = ["Detector", "DetectedPerson", "FrameError", "MODELS"]

MODELS = tuple(models.LANDMARK_FILES)
# A new detection whose landmark box overlaps a tracked person's by more than this IoU is that
# person seen twice; below it, only the joint test of `_same_body` decides, so that a person
# partly behind another can be found.
SAME_PERSON_IOU = 0.6
# Pose presence a further person needs while someone is already tracked: false detections next to
# a tracked person (tilted crops, foliage) score 0.5-0.85 on the test videos, people walking in 1.0.
EXTRA_PERSON_PRESENCE = 0.9
# Frames a new track must be seen in a row before it is output (at 30-60 fps: 67-133 ms late).
# Ghosts measured on the sports2d clip lived 1 and 3 frames.
CONFIRM_FRAMES = 4
# Two people whose confident joints lie this close (share of the body's half height |p1 - p0|),
# for at least SAME_BODY_SHARE of them, are one person found twice.
SAME_JOINT_DISTANCE = 0.1
SAME_BODY_SHARE = 0.5
# A re-detection through a crop turned sideways: body axis (p0 -> p1) turned by more than this from
# the other's and joints within TILTED_DISTANCE (median) of it. Measured on the sports2d clip: such
# duplicates lie 0.3-0.4 half heights from the person at 60-75 degrees; people upright side by side
# are not turned against each other.
TILTED_DEGREES = 30.0
TILTED_DISTANCE = 0.45
# Left/right swap test on shoulders, elbows, wrists, hips, knees, ankles: exchanging the labels
# must bring them at least this much closer to the previous frame (median distance), and the
# unexchanged ones must have jumped by more than SWAP_MIN_JUMP of the half height.
SWAP_JOINTS = np.array([11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28])
SWAP_GAIN = 0.5
SWAP_MIN_JUMP = 0.08
# Shoulder and hip widths at which a frame's labelling counts fully (share of the half height;
# about 0.23-0.3 facing the camera).
SIDE_ON_WIDTH = 0.2
HALF_HEIGHT_M = 0.85  # world landmarks (metres) -> units of |p1 - p0| in the swap test


class DetectedPerson:
    """One tracked person in one frame."""

    def __init__(self, track_id: int | None, lm: blazepose.Landmarks):
        self.id = track_id  # None while the track is not confirmed (never returned)
        self.keypoints = lm.coco17()  # (17, 3) [x, y, confidence], frame pixels
        self.world = lm.coco17_world()  # (17, 3) metres or None
        self.score = lm.presence
        self.landmarks = lm.points  # (39, 5) BlazePose landmarks, frame pixels
        self.lm = lm
        self.alignment = lm.alignment()  # hip centre and scale point (cheap re-detection test)
        self.box = lm.body_box()
        self.next_roi = lm.next_roi()
        self.seen = 1  # consecutive frames this track has been found in

    def __repr__(self) -> str:
        return f"DetectedPerson(id={self.id}, score={self.score:.2f})"

    def to_protocol(self) -> PersonKeypoints:
        world = None if self.world is None else np.round(self.world, 3).tolist()
        return PersonKeypoints(id=self.id, keypoints=self.keypoints.tolist(), world=world)


@dataclass
class _Track:
    id: int | None  # None until confirmed
    seen: int
    born: int  # order of creation: the older of two duplicates is kept
    raw: blazepose.Landmarks  # this frame's landmarks as the model labelled them
    labelling: int = 0  # the model's left/right labelling, counted from the track's first frame
    votes: tuple[float, float] = (0.0, 0.0)  # weighted frames in labelling 0 and 1
    flip: bool = False  # whether the output is the mirror image of `raw`

    def update(self, raw: blazepose.Landmarks, repair: bool = True) -> blazepose.Landmarks:
        """Take this frame's landmarks; returns them in the track's majority labelling (as the
        model labelled them if not `repair`)."""
        if not repair:
            self.raw, self.seen = raw, self.seen + 1
            return raw
        if _swapped(raw, self.raw):
            self.labelling ^= 1
        votes = list(self.votes)
        votes[self.labelling] += _side_weight(raw)
        self.votes = (votes[0], votes[1])
        if votes[0] != votes[1]:  # a tie keeps the current output
            self.flip = self.labelling != int(votes[1] > votes[0])
        self.raw, self.seen = raw, self.seen + 1
        return raw.mirrored() if self.flip else raw


class Detector:
    def __init__(
        self,
        model: str = "full",
        threads: int = 1,
        max_people: int = 4,
        detect_every: int = 10,
        min_detection: float = 0.3,
        min_presence: float = 0.5,
        confirm_frames: int = CONFIRM_FRAMES,
        repair_swaps: bool = True,
        refine_landmarks: bool = False,
    ):
        if model not in MODELS:
            raise ValueError(f"unknown model {model!r}; choose one of {', '.join(MODELS)}")
        if threads < 1 or max_people < 1 or detect_every < 1 or confirm_frames < 1:
            raise ValueError("threads, max_people, detect_every and confirm_frames must be at least 1")
        self.model = model
        self.max_people = max_people
        self.detect_every = detect_every
        self.min_detection = min_detection
        self.min_presence = min_presence
        self.confirm_frames = confirm_frames
        self.repair_swaps = repair_swaps  # False: the model's own labels (for comparison)
        # Heatmap refinement: better epipolar agreement, but off by default: the multi-camera 3D
        # built on it has worse tails on the shared clip (docs/models.md).
        self.refine_landmarks = refine_landmarks
        self._detector = blazepose.session(models.model_path(models.DETECTOR_FILE), threads)
        files = models.HEATMAP_FILES if refine_landmarks else models.LANDMARK_FILES
        self._landmarker = blazepose.session(models.model_path(files[model]), threads)
        self.reset()

    def reset(self) -> None:
        self._tracks: list[_Track] = []
        self._shape: tuple[int, ...] | None = None  # frame size the crops refer to
        self._next_id = 0
        self._born = 0
        self._since_detection = 0
        self.detector_runs = 0  # how often the person detector ran (tracking statistics)
        self.swaps_repaired = 0  # person-frames output mirrored (tracking statistics)

    def detect(self, frame: np.ndarray | bytes) -> list[DetectedPerson]:
        """Confirmed people in this frame, in track-id order; raises FrameError on an unusable
        frame."""
        image = as_bgr(frame)
        if image.shape != self._shape:  # crops are in the previous frame size's pixels
            self._tracks, self._shape = [], image.shape
        self._since_detection += 1
        # In an empty scene the first people found are taken at once (a phone pointed at a player);
        # ghosts and duplicates appear beside people already tracked.
        empty = all(t.id is None for t in self._tracks)
        found: list[tuple[_Track, DetectedPerson]] = []
        for track in self._tracks:
            raw = blazepose.landmarks(self._landmarker, image, track.raw.next_roi(), self.refine_landmarks)
            if raw.presence < self.min_presence:
                continue
            lm = track.update(raw, self.repair_swaps)
            self.swaps_repaired += track.flip
            found.append((track, DetectedPerson(track.id, lm)))
        lost = len(found) < len(self._tracks)
        if not found or lost or (len(found) < self.max_people and self._since_detection >= self.detect_every):
            new = self._find_new(image, [p for _, p in found])
            if empty and not found:
                for track, _ in new:
                    track.seen = self.confirm_frames
            found += new
        found = _merge(found)
        self._tracks = [t for t, _ in found]
        out = []
        for track, person in found:
            if track.id is None and track.seen >= self.confirm_frames:
                track.id, self._next_id = self._next_id, self._next_id + 1
            person.id, person.seen = track.id, track.seen
            if track.id is not None:
                out.append(person)
        return sorted(out, key=lambda p: p.id if p.id is not None else -1)  # every one kept has an id

    def _find_new(self, image: np.ndarray, tracked: list[DetectedPerson]) -> list[tuple[_Track, DetectedPerson]]:
        self.detector_runs += 1
        self._since_detection = 0
        found: list[tuple[_Track, DetectedPerson]] = []
        for det in blazepose.detect_people(self._detector, image, self.min_detection):
            others = [*tracked, *(p for _, p in found)]
            if len(others) >= self.max_people:
                break
            # A tracked person found again: skip without running the landmark model.
            if any(blazepose.same_person(det.alignment(), p.alignment) for p in others):
                continue
            lm = blazepose.landmarks(self._landmarker, image, det.roi(), self.refine_landmarks)
            needed = EXTRA_PERSON_PRESENCE if others else self.min_presence
            if lm.presence < needed or any(
                _duplicate(lm, p.lm) or blazepose.iou(lm.body_box(), p.box) > SAME_PERSON_IOU for p in others
            ):
                continue
            track = _Track(None, 1, self._born, lm, votes=(_side_weight(lm), 0.0))
            self._born += 1
            found.append((track, DetectedPerson(None, lm)))
        return found


def _merge(found: list[tuple[_Track, DetectedPerson]]) -> list[tuple[_Track, DetectedPerson]]:
    """Keep one track per person: confirmed before unconfirmed, then the older one."""
    order = sorted(found, key=lambda tp: (tp[0].id is None, tp[0].born))
    kept: list[tuple[_Track, DetectedPerson]] = []
    for track, person in order:
        if not any(_duplicate(person.lm, k.lm) for _, k in kept):
            kept.append((track, person))
    return kept


def _duplicate(a: blazepose.Landmarks, b: blazepose.Landmarks) -> bool:
    """Whether two landmark sets are one person: same hip centre and scale point, or most
    confident joints together (as labelled or mirrored: a duplicate may be swapped). Two real
    people one behind the other differ in most joints even when their boxes overlap."""
    if blazepose.same_person(a.alignment(), b.alignment()):
        return True
    return _same_body(a, b) or _same_body(a.mirrored(), b) or _tilted_copy(a, b)


def _half_height(a: blazepose.Landmarks, b: blazepose.Landmarks) -> float:
    return 0.5 * sum(float(np.hypot(*(x.alignment()[1] - x.alignment()[0]))) for x in (a, b))


def _same_body(a: blazepose.Landmarks, b: blazepose.Landmarks) -> bool:
    ka, kb = a.coco17(), b.coco17()
    ok = (ka[:, 2] > 0.5) & (kb[:, 2] > 0.5)
    if ok.sum() < 4:
        return False
    d = np.hypot(*(ka[ok, :2] - kb[ok, :2]).T)
    close = d < SAME_JOINT_DISTANCE * max(_half_height(a, b), 1e-6)
    return bool(close.mean() >= SAME_BODY_SHARE)


def _side_weight(lm: blazepose.Landmarks) -> float:
    """How much a frame's labelling counts: little when the person is side-on (left and right
    shoulders and hips on top of each other in the image, where the model guesses)."""
    pairs = lm.points[[11, 23], :2] - lm.points[[12, 24], :2]
    scale = max(float(np.hypot(*(lm.alignment()[1] - lm.alignment()[0]))), 1e-6)
    return float(min(1.0, np.hypot(*pairs.T).mean() / (SIDE_ON_WIDTH * scale)))


def _tilted_copy(a: blazepose.Landmarks, b: blazepose.Landmarks) -> bool:
    (a0, a1), (b0, b1) = a.alignment(), b.alignment()
    da, db = a1 - a0, b1 - b0
    cos = float(da @ db) / max(float(np.hypot(*da) * np.hypot(*db)), 1e-9)
    if np.degrees(np.arccos(np.clip(cos, -1, 1))) <= TILTED_DEGREES:
        return False
    ka, kb, km = a.coco17(), b.coco17(), a.mirrored().coco17()
    ok = (ka[:, 2] > 0.5) & (kb[:, 2] > 0.5)
    if ok.sum() < 4:
        return False
    d = min(np.median(np.hypot(*(k[ok, :2] - kb[ok, :2]).T)) for k in (ka, km))
    return bool(d < TILTED_DISTANCE * _half_height(a, b))


def _swap_features(lm: blazepose.Landmarks, scale: float) -> np.ndarray:
    """Image position in units of the half height, and the world landmarks in the same units
    (their depth separates left from right when a person is side-on to the camera)."""
    feats = [lm.points[:, :2] / scale]
    if lm.world is not None:
        feats.append(lm.world / HALF_HEIGHT_M)
    return np.hstack(feats)


def _swapped(lm: blazepose.Landmarks, prev: blazepose.Landmarks) -> bool:
    """Whether `lm` has every left/right pair exchanged relative to the previous frame."""
    scale = max(_half_height(lm, prev), 1e-6)
    now, before = _swap_features(lm, scale), _swap_features(prev, scale)
    same = np.median(np.linalg.norm(now[SWAP_JOINTS] - before[SWAP_JOINTS], axis=1))
    mirrored = np.median(np.linalg.norm(now[blazepose.MIRROR[SWAP_JOINTS]] - before[SWAP_JOINTS], axis=1))
    return bool(same > SWAP_MIN_JUMP and mirrored < SWAP_GAIN * same)
