"""OpenPose JSON folders (one per camera, one file per frame) -> a multi-camera Taiso stream.

OpenPose writes `<name>_<frame 12 digits>_keypoints.json` with `people[].pose_keypoints_2d`, a
flat [x, y, c] list in the BODY_25 (75 numbers) or COCO-18 (54) layout; a joint it did not find
is (0, 0, 0). Both layouts are mapped to COCO-17 (the neck, mid-hip and feet are dropped).
OpenPose records no time and no image size: frames are timed by their number and `fps`, and the
size comes from the calibration file or `size`.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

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

# Index into each layout for every COCO-17 joint, in COCO-17 order.
TO_COCO17 = {
    75: np.array([0, 16, 15, 18, 17, 5, 2, 6, 3, 7, 4, 12, 9, 13, 10, 14, 11]),  # BODY_25
    54: np.array([0, 15, 14, 17, 16, 5, 2, 6, 3, 7, 4, 11, 8, 12, 9, 13, 10]),  # COCO-18
}
LAYOUT_NAMES = {75: "BODY_25", 54: "COCO-18"}
_FRAME_NUMBER = re.compile(r"(\d+)(?:_keypoints)?\.json$")


class OpenPoseError(ValueError):
    """An OpenPose folder or file that cannot be imported, with the path and reason."""


@dataclass(frozen=True)
class SkippedFile:
    path: Path
    reason: str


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


def people_of(path: Path) -> list[list[list[float | None]]]:
    """COCO-17 [x, y, c] triples of every person in one file ([null, null, 0] where missing)."""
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
        if values.ndim != 1 or len(values) not in TO_COCO17:
            raise OpenPoseError(
                f"{path}: pose_keypoints_2d has {values.size} numbers; expected 75 (BODY_25) or 54 (COCO-18)"
            )
        triples = values.reshape(-1, 3)[TO_COCO17[len(values)]]
        missing = (triples[:, 2] <= 0) | ~np.isfinite(triples).all(-1)
        people.append(
            [
                [None, None, 0.0] if m else [float(x), float(y), float(c)]
                for (x, y, c), m in zip(triples, missing, strict=True)
            ]
        )
    return people


def import_openpose(
    folders: list[Path],
    fps: float = 30.0,
    size: tuple[int, int] | None = None,
    calibration: list[CalibratedCamera] | None = None,
) -> tuple[StreamHeader, list[FrameLine], list[SkippedFile]]:
    """Header, frame lines (interleaved by time) and the files that were skipped, with why.

    Camera ids are the folder names (made unique). With a calibration (one camera per folder,
    matched in order), keypoints are undistorted and the header carries each camera's K.
    """
    if calibration is not None and len(calibration) != len(folders):
        raise OpenPoseError(f"the calibration has {len(calibration)} cameras for {len(folders)} folders")
    if calibration is None and size is None:
        raise OpenPoseError("OpenPose does not record the image size: give --size WxH or --calibration")
    ids: list[str] = []
    for folder in folders:
        name = folder.name or "camera"
        ids.append(name if name not in ids else f"{name}_{len(ids)}")
    cameras, frames, skipped = [], [], []
    for c, folder in enumerate(folders):
        calib = calibration[c] if calibration else None
        if calib is not None:
            K = calib.camera.K
            cameras.append(
                CameraInfo(
                    id=ids[c],
                    width=calib.camera.width,
                    height=calib.camera.height,
                    intrinsics=Intrinsics(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2]),
                )
            )
        else:
            cameras.append(CameraInfo(id=ids[c], width=size[0], height=size[1]))
        for number, path in frame_files(folder):
            try:
                people = people_of(path)
            except OpenPoseError as exc:
                skipped.append(SkippedFile(path, str(exc)))
                continue
            if calib is not None:
                people = [_undistorted(p, calib) for p in people]
            seen = [PersonKeypoints(keypoints=p) for p in people]
            frames.append(FrameLine(camera=ids[c], t=number / fps, frame=number, people=seen))
    frames.sort(key=lambda f: (f.t, ids.index(f.camera)))
    meta = {"source": "openpose", "folders": [str(f) for f in folders]}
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
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=fps, cameras=cameras, meta=meta)
    return header, frames, skipped


def _undistorted(person: list, calib: CalibratedCamera) -> list:
    xy = np.array([[np.nan if v is None else v for v in kp[:2]] for kp in person], dtype=float)
    und = calib.undistort(xy)
    return [kp if kp[0] is None else [float(u), float(v), kp[2]] for kp, (u, v) in zip(person, und, strict=True)]
