"""Court cameras: a real one through OpenCV and a simulator of the thesis's IR view, plus a monitor.

The tracker only sees `Frame`s (grey 8-bit image + time), so the real camera (`OpenCVCamera`, any
`VideoCapture` device or file) and the simulator (`SimulatedIRCamera`, rendering a `CourtWorld`) are
interchangeable. The simulator imitates a Kinect v1 IR image looking down on the floor (§5.2.2.2):
640x480, dim textured floor, balls wrapped in reflective tape as bright discs of the true size,
vignetting, sensor noise, motion blur over the exposure, legs occluding balls, touching balls.
`FrameHealth` detects a camera that froze or went dark, which the tracker alone cannot tell apart
from balls that stopped or vanished.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import cv2
import numpy as np

from server.games.robots.world import CourtWorld, Occluder


@dataclass(frozen=True)
class Frame:
    image: np.ndarray  # (H, W) uint8
    timestamp: float  # seconds


class Camera(Protocol):
    def read(self) -> Frame | None:
        """The next frame, or None when the source has ended or failed."""
        ...

    def close(self) -> None: ...


class OpenCVCamera:
    """A `cv2.VideoCapture` (device index or file/URL); colour frames are converted to grey."""

    def __init__(self, source: int | str, fps: float = 30.0) -> None:
        self._capture = cv2.VideoCapture(source)
        if not self._capture.isOpened():
            raise OSError(f"camera {source!r} could not be opened")
        self._fps = fps
        self._index = 0

    def read(self) -> Frame | None:
        ok, image = self._capture.read()
        if not ok or image is None:
            return None
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        msec = self._capture.get(cv2.CAP_PROP_POS_MSEC)
        self._index += 1
        timestamp = msec / 1000.0 if msec > 0 else self._index / self._fps
        return Frame(image, timestamp)

    def close(self) -> None:
        self._capture.release()


class CameraFault(StrEnum):
    NONE = "none"
    FROZEN = "frozen"  # the driver keeps delivering the same image
    DARK = "dark"  # IR emitter off, lens covered


@dataclass
class IRRenderParams:
    floor_level: float = 32.0
    floor_texture: float = 8.0
    tape_level: float = 225.0
    tape_variation: float = 25.0  # per-ball reflectivity spread
    vignetting: float = 0.25  # brightness loss at the image corners
    noise_sigma: float = 5.0
    exposure_s: float = 1 / 60
    blur_samples: int = 5


@dataclass
class SimulatedIRCamera:
    """Renders a `CourtWorld` as the down-looking IR camera sees it; `fault` injects failures."""

    world: CourtWorld
    params: IRRenderParams = field(default_factory=IRRenderParams)
    seed: int = 1
    fault: CameraFault = CameraFault.NONE

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        w, h = self.world.geometry.image_size
        p = self.params
        low = self.rng.normal(0.0, 1.0, (h // 16 + 1, w // 16 + 1)).astype(np.float32)
        texture = cv2.resize(low, (w, h), interpolation=cv2.INTER_CUBIC)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        rr = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
        self._gain = (1.0 - p.vignetting * rr).astype(np.float32)
        self._floor = (p.floor_level + p.floor_texture * texture) * self._gain
        spread = p.tape_variation / p.tape_level
        self._reflectivity = 1.0 - self.rng.uniform(0.0, spread, self.world.n_balls)
        # Sensor noise: a frame's noise is a window at a random offset into one long draw. Drawing
        # 640x480 normals each frame was most of a simulated match's time; a window is as white.
        self._noise = self.rng.normal(0.0, p.noise_sigma, 2 * w * h).astype(np.float32)
        self._last: np.ndarray | None = None

    def read(self) -> Frame:
        if self.fault == CameraFault.FROZEN and self._last is not None:
            return Frame(self._last, self.world.time)
        image = self.render()
        if self.fault == CameraFault.DARK:
            image = np.clip(self.rng.normal(3.0, 2.0, image.shape), 0, 255).astype(np.uint8)
        self._last = image
        return Frame(image, self.world.time)

    def close(self) -> None:
        self._last = None

    def render(self) -> np.ndarray:
        geo, p = self.world.geometry, self.params
        w, h = geo.image_size
        img = self._floor.copy()
        r = geo.ball_radius_px
        shifts = np.linspace(0.0, p.exposure_s, p.blur_samples)
        pad = int(np.ceil(r + 2))
        for i in range(self.world.n_balls):
            c = geo.to_px(self.world.pos[i])
            trail = c[None, :] - geo.to_px(self.world.vel[i])[None, :] * shifts[:, None]
            lo = np.floor(trail.min(axis=0) - pad).astype(int)
            hi = np.ceil(trail.max(axis=0) + pad).astype(int)
            x0, y0 = max(lo[0], 0), max(lo[1], 0)
            x1, y1 = min(hi[0], w), min(hi[1], h)
            if x0 >= x1 or y0 >= y1:
                continue  # out of view
            ys, xs = np.mgrid[y0:y1, x0:x1].astype(np.float32)
            cover = np.zeros_like(xs)
            for cx, cy in trail:  # pixel centres at integer + 0.5
                d = np.sqrt((xs + 0.5 - cx) ** 2 + (ys + 0.5 - cy) ** 2)
                cover += np.clip(r + 0.5 - d, 0.0, 1.0)
            cover /= len(trail)
            level = p.tape_level * self._reflectivity[i] * self._gain[y0:y1, x0:x1]
            patch = img[y0:y1, x0:x1]
            img[y0:y1, x0:x1] = patch + cover * (level - patch)
        for occ in self.world.occluders:
            self._draw_occluder(img, occ)
        start = int(self.rng.integers(w * h))
        img += self._noise[start : start + w * h].reshape(h, w)
        return np.clip(img, 0, 255).astype(np.uint8)

    def _draw_occluder(self, img: np.ndarray, occ: Occluder) -> None:
        geo = self.world.geometry
        c = geo.to_px(occ.center)
        axes = (max(1, round(occ.half_axes[0] * geo.px_per_m)), max(1, round(occ.half_axes[1] * geo.px_per_m)))
        mask = np.zeros(img.shape, np.uint8)
        cv2.ellipse(mask, (round(c[0]), round(c[1])), axes, np.degrees(occ.angle), 0, 360, 255, -1)
        img[mask > 0] = occ.intensity


@dataclass
class FrameHealth:
    """Flags a frozen or dark camera from the frames themselves (no help from the driver)."""

    dark_max: int = 40  # no pixel brighter than this: no tape can be seen
    frozen_frames: int = 5  # identical frames in a row (real sensors always have noise)
    _last: np.ndarray | None = None
    _same: int = 0

    def check(self, frame: Frame | None) -> CameraFault | None:
        """None when the frame is usable; else which fault (a missing frame counts as frozen)."""
        if frame is None:
            return CameraFault.FROZEN
        image = frame.image
        if self._last is not None and self._last.shape == image.shape and np.array_equal(self._last, image):
            self._same += 1
        else:
            self._same = 0
        self._last = image
        if int(image.max()) <= self.dark_max:
            return CameraFault.DARK
        if self._same >= self.frozen_frames:
            return CameraFault.FROZEN
        return None
