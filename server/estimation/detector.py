"""Camera frames -> people -> COCO-17 keypoints, with BlazePose on onnxruntime (offline).

Public API (one `Detector` per camera stream, since it tracks people between that stream's frames)::

    det = Detector(model="full", threads=1)        # "lite" | "full" | "heavy"
    people = det.detect(jpeg_bytes)                # or a BGR / grey / BGRA uint8 array
    for p in people:
        p.id          # track id, stable while the person stays tracked in this stream
        p.keypoints   # (17, 3) float: [x, y, confidence] in original-frame pixels, COCO-17 order
        p.score       # pose-presence probability of the landmark model
        p.to_protocol()  # -> server.protocol.stream.PersonKeypoints
    det.reset()                                    # forget the tracks (new scene or camera)

Per frame: every tracked person's crop (from the previous frame's landmarks 33/34) goes straight
to the landmark model, so the person detector is skipped while people are tracked; it runs when
nobody is tracked, when a track was lost, and every `detect_every` frames while fewer than
`max_people` are tracked (to pick up newcomers). A track ends when the landmark model's presence
falls below `min_presence`; two tracks that converge on one person are merged.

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

import numpy as np

from server import models
from server.estimation.detection import blazepose
from server.estimation.detection.frames import FrameError, as_bgr
from server.protocol.stream import PersonKeypoints

__all__ = ["Detector", "DetectedPerson", "FrameError", "MODELS"]

MODELS = tuple(models.LANDMARK_FILES)
# A new detection whose landmark box overlaps a tracked person's by more than this IoU is that
# person seen twice (often with a tilted crop). Measured on the test videos: such duplicates
# 0.3-0.8, new real people 0.0-0.1 when they appear.
SAME_PERSON_IOU = 0.3
# Pose presence a further person needs while someone is already tracked: false detections next to
# a tracked person (tilted crops, foliage) score 0.5-0.85 on the test videos, people walking in 1.0.
EXTRA_PERSON_PRESENCE = 0.9


class DetectedPerson:
    """One tracked person in one frame."""

    def __init__(self, track_id: int, lm: blazepose.Landmarks):
        self.id = track_id
        self.keypoints = lm.coco17()  # (17, 3) [x, y, confidence], frame pixels
        self.score = lm.presence
        self.landmarks = lm.points  # (39, 5) BlazePose landmarks, frame pixels
        self.alignment = lm.alignment()  # hip centre and scale point (cheap re-detection test)
        self.box = lm.body_box()
        self.next_roi = lm.next_roi()

    def __repr__(self) -> str:
        return f"DetectedPerson(id={self.id}, score={self.score:.2f})"

    def to_protocol(self) -> PersonKeypoints:
        return PersonKeypoints(id=self.id, keypoints=self.keypoints.tolist())


class Detector:
    def __init__(
        self,
        model: str = "full",
        threads: int = 1,
        max_people: int = 4,
        detect_every: int = 10,
        min_detection: float = 0.3,
        min_presence: float = 0.5,
    ):
        if model not in MODELS:
            raise ValueError(f"unknown model {model!r}; choose one of {', '.join(MODELS)}")
        if threads < 1 or max_people < 1 or detect_every < 1:
            raise ValueError("threads, max_people and detect_every must be at least 1")
        self.model = model
        self.max_people = max_people
        self.detect_every = detect_every
        self.min_detection = min_detection
        self.min_presence = min_presence
        self._detector = blazepose.session(models.model_path(models.DETECTOR_FILE), threads)
        self._landmarker = blazepose.session(models.model_path(models.LANDMARK_FILES[model]), threads)
        self.reset()

    def reset(self) -> None:
        self._tracks: dict[int, blazepose.Roi] = {}  # track id -> crop for the next frame
        self._shape: tuple[int, ...] | None = None  # frame size the crops refer to
        self._next_id = 0
        self._since_detection = 0
        self.detector_runs = 0  # how often the person detector ran (tracking statistics)

    def detect(self, frame: np.ndarray | bytes) -> list[DetectedPerson]:
        """People in this frame, in track-id order; raises FrameError on an unusable frame."""
        image = as_bgr(frame)
        if image.shape != self._shape:  # crops are in the previous frame size's pixels
            self._tracks, self._shape = {}, image.shape
        self._since_detection += 1
        people: list[DetectedPerson] = []
        for track_id, roi in self._tracks.items():
            lm = blazepose.landmarks(self._landmarker, image, roi)
            if lm.presence >= self.min_presence:
                people.append(DetectedPerson(track_id, lm))
        lost = len(people) < len(self._tracks)
        if not people or lost or (len(people) < self.max_people and self._since_detection >= self.detect_every):
            people += self._find_new(image, people)
        people = _merge(people)
        self._tracks = {p.id: p.next_roi for p in people}
        return people

    def _find_new(self, image: np.ndarray, tracked: list[DetectedPerson]) -> list[DetectedPerson]:
        self.detector_runs += 1
        self._since_detection = 0
        found: list[DetectedPerson] = []
        for det in blazepose.detect_people(self._detector, image, self.min_detection):
            if len(tracked) + len(found) >= self.max_people:
                break
            # A tracked person found again: skip without running the landmark model.
            if any(blazepose.same_person(det.alignment(), p.alignment) for p in tracked):
                continue
            lm = blazepose.landmarks(self._landmarker, image, det.roi())
            others = [*tracked, *found]
            needed = EXTRA_PERSON_PRESENCE if others else self.min_presence
            if lm.presence < needed or _overlaps(lm.body_box(), others):
                continue
            found.append(DetectedPerson(self._next_id, lm))
            self._next_id += 1
        return found


def _merge(people: list[DetectedPerson]) -> list[DetectedPerson]:
    """Drop the later-born of two tracks that converged on one person (same hip centre and scale
    point; their boxes may overlap a lot while two real people stand one behind the other)."""
    kept: list[DetectedPerson] = []
    for p in sorted(people, key=lambda p: p.id):
        if not any(blazepose.same_person(p.alignment, k.alignment) for k in kept):
            kept.append(p)
    return kept


def _overlaps(box: np.ndarray, people: list[DetectedPerson]) -> bool:
    return any(blazepose.iou(box, p.box) > SAME_PERSON_IOU for p in people)
