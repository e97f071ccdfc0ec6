"""OpenPose-format JSON folders (one per camera, one file per frame) -> a multi-camera Taiso stream.

OpenPose writes `<name>_<frame 12 digits>_keypoints.json` with `people[].pose_keypoints_2d`, a
flat [x, y, c] list; a joint it did not find is (0, 0, 0). Pose2Sim's RTMPose path writes the same
files (`<name>_<frame>.json`). The layouts read (`LAYOUTS`, their published keypoint orders) are
OpenPose's BODY_25, BODY_25B and COCO (18 points), and RTMPose's HALPE_26, COCO_133 and COCO_17;
each is mapped to COCO-17 by joint name (neck, mid-hip, head, feet, face and hands are dropped).
The layout is recognised from the number of keypoints, and between the two 25-point layouts from
the anatomy (`recognise_25`); where the data cannot tell, the caller must name it.
OpenPose records no time and no image size: frames are timed by their number and `fps`, and the
size comes from the calibration file or `size`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    Intrinsics,
    PersonKeypoints,
    StreamHeader,
)

from .calibration_toml import CalibratedCamera


def _names(text: str) -> tuple[str, ...]:
    return tuple(text.split())


COCO17_NAMES = _names(
    "Nose LEye REye LEar REar LShoulder RShoulder LElbow RElbow LWrist RWrist LHip RHip LKnee RKnee LAnkle RAnkle"
)
_FEET = _names("LBigToe LSmallToe LHeel RBigToe RSmallToe RHeel")
# Keypoint names in each layout's order (OpenPose output docs and experimental-models README;
# Pose2Sim's skeletons.py for HALPE_26 and COCO_133).
LAYOUTS: dict[str, tuple[str, ...]] = {
    "BODY_25": _names("Nose Neck RShoulder RElbow RWrist LShoulder LElbow LWrist MidHip RHip RKnee RAnkle "
                      "LHip LKnee LAnkle REye LEye REar LEar") + _FEET,
    "BODY_25B": COCO17_NAMES + ("UpperNeck", "HeadTop") + _FEET,
    "COCO_18": _names("Nose Neck RShoulder RElbow RWrist LShoulder LElbow LWrist RHip RKnee RAnkle LHip "
                      "LKnee LAnkle REye LEye REar LEar"),
    "HALPE_26": COCO17_NAMES + _names("Head Neck Hip LBigToe RBigToe LSmallToe RSmallToe LHeel RHeel"),
    "COCO_133": COCO17_NAMES + _FEET + tuple(f"{part}{i}" for part, n in (("Face", 68), ("LHand", 21),
                                                                         ("RHand", 21)) for i in range(n)),
    "COCO_17": COCO17_NAMES,
}  # fmt: skip
# Index into each layout of every COCO-17 joint, in COCO-17 order.
TO_COCO17 = {name: np.array([names.index(j) for j in COCO17_NAMES]) for name, names in LAYOUTS.items()}
_BY_COUNT: dict[int, list[str]] = {}
for _layout, _joints in LAYOUTS.items():
    _BY_COUNT.setdefault(len(_joints), []).append(_layout)
_FRAME_NUMBER = re.compile(r"(\d+)(?:_keypoints)?\.json$")


class OpenPoseError(ValueError):
    """An OpenPose folder or file that cannot be imported, with the path and reason."""


class MissingInfo(OpenPoseError):
    """What the files do not say and the caller must give (the frame rate, the image size)."""


@dataclass(frozen=True)
class SkippedFile:
    path: Path
    reason: str


def layout_name(text: str) -> str:
    """The canonical name of a layout given as `body-25b`, `COCO-18`, `coco` …"""
    key = re.sub(r"[^0-9A-Z]", "", text.upper())
    aliases = {re.sub(r"[^0-9A-Z]", "", n): n for n in LAYOUTS} | {"COCO": "COCO_18", "BODY25B": "BODY_25B"}
    if key not in aliases:
        raise OpenPoseError(f"unknown layout {text!r}; Taiso reads {', '.join(LAYOUTS)}")
    return aliases[key]


def frame_files(folder: Path) -> list[tuple[int, Path]]:
    """(frame number, path) of every OpenPose JSON file in a folder, by frame number."""
    if not folder.is_dir():
        raise OpenPoseError(f"{folder}: not a folder")
    found = []
    for path in folder.iterdir():
        match = _FRAME_NUMBER.search(path.name)
        if path.is_file() and match:
            found.append((int(match.group(1)), path))
    if not found:
        raise OpenPoseError(f"{folder}: no OpenPose *_keypoints.json files")
    return sorted(found)


def raw_people(path: Path) -> list[np.ndarray]:
    """Every person's (K, 3) [x, y, c] array in one file, in the file's own layout."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise OpenPoseError(f"{path}: not readable JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("people"), list):
        raise OpenPoseError(f"{path}: no `people` list")
    people = []
    for person in data["people"]:
        flat = person.get("pose_keypoints_2d") if isinstance(person, dict) else None
        try:
            values = np.asarray(flat, dtype=float)
        except (TypeError, ValueError):
            raise OpenPoseError(f"{path}: pose_keypoints_2d is not a list of numbers") from None
        if values.ndim != 1 or values.size % 3 or values.size == 0:
            raise OpenPoseError(f"{path}: pose_keypoints_2d has {values.size} numbers, not [x, y, c] triples")
        people.append(values.reshape(-1, 3))
    return people


def _known_counts() -> str:
    return ", ".join(f"{n} {len(LAYOUTS[n])}" for n in LAYOUTS)


def _body_scale(pts: np.ndarray, a: int, b: int, c: int, d: int) -> float:
    """Distance between the midpoints of joints a-b and c-d (shoulders and hips: the torso)."""
    return float(np.linalg.norm((pts[a] + pts[b]) / 2 - (pts[c] + pts[d]) / 2))


def recognise_25(people: list[np.ndarray]) -> str | None:
    """BODY_25 or BODY_25B from the anatomy of 25-point people, or None when the data cannot
    tell. Read as BODY_25, a BODY_25 person's neck (1) lies between its shoulders (2, 5) and its
    mid-hip (8) between its hips (9, 12); read as BODY_25B, a BODY_25B person's eyes (1, 2) lie
    next to its nose (0). Each residual is relative to the torso of that reading; the medians
    over all people must differ by 2x and the smaller be below 0.25 of a torso."""
    res_a, res_b = [], []
    for p in people:
        ok = p[:, 2] > 0
        pts = p[:, :2]
        if ok[[1, 2, 5, 8, 9, 12]].all():
            torso = _body_scale(pts, 2, 5, 9, 12)
            if torso > 0:
                res_a.append((np.linalg.norm(pts[1] - (pts[2] + pts[5]) / 2)
                              + np.linalg.norm(pts[8] - (pts[9] + pts[12]) / 2)) / 2 / torso)  # fmt: skip
        if ok[[0, 1, 2, 5, 6, 11, 12]].all():
            torso = _body_scale(pts, 5, 6, 11, 12)
            if torso > 0:
                res_b.append((np.linalg.norm(pts[1] - pts[0]) + np.linalg.norm(pts[2] - pts[0])) / 2 / torso)
    a = float(np.median(res_a)) if res_a else np.inf
    b = float(np.median(res_b)) if res_b else np.inf
    if a < 0.25 and a * 2 < b:
        return "BODY_25"
    if b < 0.25 and b * 2 < a:
        return "BODY_25B"
    return None


def choose_layout(people: list[np.ndarray], layout: str | None, others: Sequence[np.ndarray] = ()) -> str:
    """The layout of one camera's people: the named one, after checking the keypoint count, else
    recognised from the data; a 25-point camera whose data cannot tell is decided by the
    25-point people of all cameras (`others`)."""
    counts = sorted({len(p) for p in people})
    if layout is not None:
        name = layout_name(layout)
        wrong = [n for n in counts if n != len(LAYOUTS[name])]
        if wrong:
            raise OpenPoseError(f"{name} has {len(LAYOUTS[name])} keypoints, but the files have {wrong[0]}")
        return name
    if not counts:
        return "BODY_25"  # nobody in any file: the layout does not matter
    unknown = [n for n in counts if n not in _BY_COUNT]
    if unknown:
        raise OpenPoseError(
            f"the files have people with {unknown[0]} keypoints, a layout Taiso does not know "
            f"(it reads {_known_counts()})"
        )
    if len(counts) > 1:
        names = " and ".join("/".join(_BY_COUNT[n]) for n in counts)
        raise OpenPoseError(f"the files of one camera mix different layouts ({names})")
    candidates = _BY_COUNT[counts[0]]
    if len(candidates) == 1:
        return candidates[0]
    found = recognise_25(people) or recognise_25([p for p in others if len(p) == 25])
    if found is None:
        raise OpenPoseError(
            "25 keypoints per person could be BODY_25 or BODY_25B and the data does not tell "
            "(too few people with neck, shoulders, hips or eyes); give --layout BODY_25 or "
            "--layout BODY_25B"
        )
    return found


def to_coco17(person: np.ndarray, layout: str) -> list[list[float | None]]:
    """COCO-17 [x, y, c] triples of one person ([null, null, 0] where missing)."""
    triples = person[TO_COCO17[layout]]
    missing = (triples[:, 2] <= 0) | ~np.isfinite(triples).all(-1)
    return [[None, None, 0.0] if m else [float(x), float(y), float(c)]
            for (x, y, c), m in zip(triples, missing, strict=True)]  # fmt: skip


VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")


@dataclass(frozen=True)
class VideoInfo:
    path: Path
    fps: float
    width: int
    height: int


class Imported(NamedTuple):
    header: StreamHeader
    frames: list[FrameLine]
    skipped: list[SkippedFile]
    notes: list[str]  # warnings for the user: a video's size that differs from the calibration's …


def camera_id(folder: Path) -> str:
    """A folder's camera id: its name without Pose2Sim's `_json` suffix."""
    return folder.name.removesuffix("_json") or folder.name or "camera"


def video_next_to(folder: Path, stems: set[str]) -> VideoInfo | None:
    """The video a JSON folder came from, when it is still there: a video named like the camera
    (or like the JSON files' prefix) beside the folder or in a `videos/` folder next to it or
    one level up (Pose2Sim's project layout: videos/cam01.mp4 and pose/cam01_json/)."""
    import cv2

    wanted = {s.lower() for s in stems if s}
    for place in (folder.parent, folder.parent / "videos", folder.parent.parent / "videos"):
        if not place.is_dir():
            continue
        for path in sorted(place.iterdir()):
            if path.suffix.lower() in VIDEO_SUFFIXES and path.stem.lower() in wanted and path.is_file():
                cap = cv2.VideoCapture(str(path))
                try:
                    fps = cap.get(cv2.CAP_PROP_FPS)
                    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
                finally:
                    cap.release()
                if fps > 0 and w > 0 and h > 0:
                    return VideoInfo(path, float(fps), w, h)
    return None


def _json_prefix(path: Path) -> str:
    """`cam01` of `cam01_000000000012_keypoints.json` (OpenPose names files after the video)."""
    return re.sub(r"_?\d+(?:_keypoints)?\.json$", "", path.name)


def import_openpose(
    folders: list[Path],
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    calibration: list[CalibratedCamera] | None = None,
    layout: str | None = None,
) -> Imported:
    """Header, frame lines (interleaved by time), the files that were skipped with why, and notes.

    Camera ids are the folder names (without `_json`, made unique). `calibration` has one camera
    per folder, in the folders' order (`calibration_toml.match_by_name` pairs them): keypoints
    are undistorted and the header carries each camera's K. The frame rate is `fps`, else read
    from each folder's video (`video_next_to`); the image size the calibration's, else the
    video's, else `size`.
    """
    if calibration is not None and len(calibration) != len(folders):
        raise OpenPoseError(f"the calibration has {len(calibration)} cameras for {len(folders)} folders")
    if fps is not None and not fps > 0:
        raise OpenPoseError("the frame rate must be positive")
    ids: list[str] = []
    for folder in folders:
        name = camera_id(folder)
        ids.append(name if name not in ids else f"{name}_{len(ids)}")
    files = [frame_files(folder) for folder in folders]
    videos = [video_next_to(folder, {camera_id(folder), _json_prefix(fl[0][1])})
              for folder, fl in zip(folders, files, strict=True)]  # fmt: skip
    notes: list[str] = []
    rates = _frame_rates(ids, folders, videos, fps)
    cameras = [_camera_info(ids[c], calibration[c] if calibration else None, videos[c], size, notes)
               for c in range(len(folders))]  # fmt: skip
    skipped: list[SkippedFile] = []
    raw: list[list[tuple[int, list[np.ndarray]]]] = []
    for fl in files:
        read = []
        for number, path in fl:
            try:
                read.append((number, raw_people(path)))
            except OpenPoseError as exc:
                skipped.append(SkippedFile(path, str(exc)))
        raw.append(read)
    everyone = [p for read in raw for _, people in read for p in people]
    layouts: list[str] = []
    for c, read in enumerate(raw):
        try:
            layouts.append(choose_layout([p for _, people in read for p in people], layout, everyone))
        except OpenPoseError as exc:
            raise OpenPoseError(f"{folders[c]}: {exc}") from None
    frames = []
    for c, read in enumerate(raw):
        calib = calibration[c] if calibration else None
        for number, people in read:
            kps = [to_coco17(p, layouts[c]) for p in people]
            if calib is not None:
                kps = [_undistorted(p, calib) for p in kps]
            seen = [PersonKeypoints(keypoints=p) for p in kps]
            frames.append(FrameLine(camera=ids[c], t=number / rates[c], frame=number, people=seen))
    frames.sort(key=lambda f: (f.t, ids.index(f.camera)))
    meta: dict = {
        "source": "openpose",
        "layouts": dict(zip(ids, layouts, strict=True)),
        "folders": [str(f) for f in folders],
    }
    if calibration:
        meta["calibration"] = {
            ids[c]: {
                "name": cal.name,
                "rotation": cal.camera.R.tolist(),
                "translation": cal.camera.t.tolist(),
                "undistorted": True,
            }
            for c, cal in enumerate(calibration)
        }
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=rates[0], cameras=cameras, meta=meta)
    return Imported(header, frames, skipped, notes)


def _frame_rates(ids: list[str], folders: list[Path], videos: list[VideoInfo | None], fps: float | None) -> list[float]:
    if fps is not None:
        return [fps] * len(ids)
    rates = [v.fps for v in videos if v is not None]
    if len(rates) < len(videos):
        missing = [str(f) for f, v in zip(folders, videos, strict=True) if v is None]
        raise MissingInfo(
            f"OpenPose does not record the frame rate and there is no video next to {missing[0]} "
            "to read it from: give --fps"
        )
    return rates


def _camera_info(cid: str, calib: CalibratedCamera | None, video: VideoInfo | None, size: tuple[int, int] | None,
                 notes: list[str]) -> CameraInfo:  # fmt: skip
    if calib is not None:
        cam = calib.camera
        if video is not None and (video.width, video.height) != (cam.width, cam.height):
            notes.append(
                f"size_mismatch: {video.path.name} is {video.width}x{video.height} but the calibration's "
                f"{calib.name} is {cam.width}x{cam.height}; its keypoints may not fit the calibration"
            )
        K = cam.K
        return CameraInfo(id=cid, width=cam.width, height=cam.height,
                          intrinsics=Intrinsics(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2]))  # fmt: skip
    if video is not None:
        return CameraInfo(id=cid, width=video.width, height=video.height)
    if size is None:
        raise MissingInfo(
            f"OpenPose does not record the image size and there is no video next to camera {cid} "
            "to read it from: give --size WxH or --calibration"
        )
    return CameraInfo(id=cid, width=size[0], height=size[1])


def _undistorted(person: list, calib: CalibratedCamera) -> list:
    xy = np.array([[np.nan if v is None else v for v in kp[:2]] for kp in person], dtype=float)
    und = calib.undistort(xy)
    return [kp if kp[0] is None else [float(u), float(v), kp[2]] for kp, (u, v) in zip(person, und, strict=True)]
