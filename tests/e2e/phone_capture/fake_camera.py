"""The fake camera's video: /work/shared/data/sports2d/demo.mp4 (people walking in a park, 1768x994,
30 fps) as a Y4M file that Chromium plays as the phone camera (`--use-file-for-fake-video-capture`);
and a person filmed from behind (cam03 of the shared four-camera recording, upright 1088x1920).

Made once with OpenCV into the user cache (`$XDG_CACHE_HOME/taiso/e2e/`), never into the repository.
Y4M: a text header, then per frame `FRAME\\n` and the Y, U, V planes (4:2:0).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

SHARED = Path(__file__).resolve().parents[4] / "shared" / "data"
DEMO_VIDEO = Path(os.environ.get("TAISO_DEMO_VIDEO") or SHARED / "sports2d" / "demo.mp4")
BACK_VIEW_VIDEO = Path(os.environ.get("TAISO_SHARED_DATA") or SHARED) / "pose2sim_multiperson" / "videos" / "cam03.mp4"
WIDTH, HEIGHT, FPS = 640, 360, 15


def cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "taiso" / "e2e"


def y4m_frame(bgr: np.ndarray) -> bytes:
    yuv = cv2.cvtColor(bgr, cv2.COLOR_BGR2YUV_I420)  # (H * 3/2, W): Y, then U, then V
    return b"FRAME\n" + yuv.tobytes()


def portrait(bgr: np.ndarray) -> np.ndarray:
    """The middle of a landscape picture, 3:4 upright: what a phone held upright films."""
    h, w = bgr.shape[:2]
    crop = (w - h * 3 // 4) // 2
    return bgr[:, crop : w - crop]


def demo_y4m(upright: bool = False) -> Path:
    """The cached Y4M of the demo video (made on first use); `upright`: 360x480, as a phone held
    upright films (the tallest preview the page has to fit)."""
    width, height = (HEIGHT, HEIGHT * 4 // 3) if upright else (WIDTH, HEIGHT)
    return video_y4m(DEMO_VIDEO, "demo", width, height, portrait if upright else None)


def back_view_y4m() -> Path:
    """The cached Y4M of a person with their back to the camera, 360x640 (upright, as filmed)."""
    return video_y4m(BACK_VIEW_VIDEO, "back-view", HEIGHT, 640)


def video_y4m(
    source: Path, name: str, width: int, height: int, crop: Callable[[np.ndarray], np.ndarray] | None = None
) -> Path:
    """`source` at FPS and width x height (after `crop` of each picture, if given), as a Y4M in the
    cache, made on first use."""
    out = cache_dir() / f"{name}-{width}x{height}-{FPS}fps.y4m"
    if out.is_file():
        return out
    if not source.is_file():
        raise FileNotFoundError(f"the video is missing: {source}")
    video = cv2.VideoCapture(str(source))
    step = max(1, round(video.get(cv2.CAP_PROP_FPS) / FPS))
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_suffix(".partial")
    with partial.open("wb") as f:
        f.write(f"YUV4MPEG2 W{width} H{height} F{FPS}:1 Ip A1:1 C420jpeg\n".encode())
        index = 0
        while True:
            ok, frame = video.read()
            if not ok:
                break
            if index % step == 0:
                picture = crop(frame) if crop else frame
                f.write(y4m_frame(cv2.resize(picture, (width, height), interpolation=cv2.INTER_AREA)))
            index += 1
    video.release()
    if index == 0:
        partial.unlink()
        raise RuntimeError(f"OpenCV could not read {source}")
    partial.replace(out)
    return out
