"""Camera calibration files in the TOML layout of anipose and Pose2Sim.

One table per camera (`[cam_01]` ...) with `name`, `size` [width, height], `matrix` (3x3 K),
`distortions` (k1, k2, p1, p2), `rotation` (Rodrigues vector, world -> camera) and `translation`
(metres); other tables such as `[metadata]` are ignored. A file that does not parse raises
`CalibrationFileError` naming the table and key, never a bare KeyError.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from server.estimation.multiview.rig import Camera


class CalibrationFileError(ValueError):
    """A calibration file that cannot be used, with the reason."""


@dataclass(frozen=True)
class CalibratedCamera:
    name: str
    camera: Camera
    distortions: np.ndarray  # (4,) or (5,) OpenCV coefficients

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """Undistorted pixel coordinates (..., 2) in the same K; NaN stays NaN."""
        flat = np.asarray(pixels, float).reshape(-1, 2)
        ok = np.isfinite(flat).all(-1)
        out = np.full_like(flat, np.nan)
        if ok.any():
            K = self.camera.K
            und = cv2.undistortPoints(flat[ok].reshape(-1, 1, 2), K, self.distortions, P=K)
            out[ok] = und.reshape(-1, 2)
        return out.reshape(np.shape(pixels))


def _array(table: dict, key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    if key not in table:
        raise CalibrationFileError(f"[{where}] has no `{key}`")
    try:
        value = np.asarray(table[key], dtype=float)
    except (TypeError, ValueError):
        raise CalibrationFileError(f"[{where}] `{key}` is not a list of numbers") from None
    if value.shape != shape or not np.isfinite(value).all():
        raise CalibrationFileError(f"[{where}] `{key}` must be {shape} finite numbers, got {value.shape}")
    return value


def parse_calibration(text: str) -> list[CalibratedCamera]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationFileError(f"not valid TOML: {exc}") from None
    cameras = []
    for key, table in data.items():
        if key == "metadata" or not isinstance(table, dict):
            continue
        size = _array(table, "size", (2,), key)
        K = _array(table, "matrix", (3, 3), key)
        dist = np.asarray(table.get("distortions", [0.0, 0.0, 0.0, 0.0]), dtype=float)
        if dist.ndim != 1 or len(dist) not in (4, 5, 8) or not np.isfinite(dist).all():
            raise CalibrationFileError(f"[{key}] `distortions` must be 4, 5 or 8 numbers")
        rvec = _array(table, "rotation", (3,), key)
        t = _array(table, "translation", (3,), key)
        if table.get("fisheye", False):
            raise CalibrationFileError(f"[{key}] fisheye cameras are not supported")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or (size <= 0).any():
            raise CalibrationFileError(f"[{key}] focal lengths and size must be positive")
        R = cv2.Rodrigues(rvec)[0]
        camera = Camera(K=K, width=int(round(size[0])), height=int(round(size[1])), R=R, t=t)
        cameras.append(CalibratedCamera(str(table.get("name", key)), camera, dist))
    if not cameras:
        raise CalibrationFileError("no camera table (such as [cam_01]) in the file")
    return cameras


def read_calibration(path: Path | str) -> list[CalibratedCamera]:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationFileError(f"cannot read {path}: {exc}") from None
    return parse_calibration(text)


def camera_key(name: str) -> str:
    """A camera name reduced for matching: case, separators, a `_json` folder suffix and leading
    zeros dropped, so that `cam01`, `cam_01`, `Cam1` and Pose2Sim's `cam01_json` all match."""
    name = name.lower().removesuffix("_json")
    name = re.sub(r"[^0-9a-z]", "", name)
    return re.sub(r"\d+", lambda m: str(int(m.group())), name)


def match_by_name(ids: list[str], calibrated: list[CalibratedCamera]) -> dict[str, CalibratedCamera] | None:
    """The calibrated camera of every id, matched by name (`camera_key`), or None when some id
    matches no calibrated camera or two ids match the same one. A subset of the file's cameras
    is fine: two of four cameras match as well as four."""
    by_key: dict[str, CalibratedCamera] = {}
    for cal in calibrated:
        by_key.setdefault(camera_key(cal.name), cal)
    found: dict[str, CalibratedCamera] = {}
    for i in ids:
        match = by_key.get(camera_key(i))
        if match is None:
            return None
        found[i] = match
    return found if len({id(c) for c in found.values()}) == len(ids) else None


def cameras_by_id(ids: list[str], calibrated: list[CalibratedCamera]) -> dict[str, Camera]:
    """Calibrated cameras keyed by stream camera id: by name when every id matches one
    (`match_by_name`), else in order (Pose2Sim lists cameras in the order of its video folders)."""
    named = match_by_name(ids, calibrated)
    if named is not None:
        return {i: c.camera for i, c in named.items()}
    if len(ids) != len(calibrated):
        names = ", ".join(c.name for c in calibrated)
        raise CalibrationFileError(
            f"stream cameras {', '.join(ids)} do not match the calibrated cameras ({names}) by name, "
            f"and there are {len(calibrated)} calibrated cameras for {len(ids)} stream cameras"
        )
    return {i: c.camera for i, c in zip(ids, calibrated, strict=True)}
