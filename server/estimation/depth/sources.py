"""Where depth frames come from, behind one interface: a real camera, a recording, a simulation.

`DepthSource.read(timeout)` returns the next frame, or None when none came in time (a camera that
stopped): the caller reports `camera_stopped` and keeps the session. The real driver is Intel
RealSense through its maintained package `pyrealsense2` (optional extra `taiso[depth]`), imported
only when a camera is opened.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Protocol

import numpy as np

from server.estimation.depth.frames import DepthFrame, DepthIntrinsics
from server.estimation.depth.recording import read_frames, read_header


class DepthCameraError(RuntimeError):
    """A camera that cannot be opened; the message says what to do."""


class DepthSource(Protocol):
    intrinsics: DepthIntrinsics

    def read(self, timeout: float = 1.0) -> DepthFrame | None: ...

    def close(self) -> None: ...


class RecordedDepth:
    """A `taiso-depth` recording played back frame by frame; None at its end."""

    def __init__(self, path: Path | str):
        self.intrinsics, self.fps, self.meta = read_header(path)
        self._frames: Iterator[DepthFrame] = read_frames(path)

    def read(self, timeout: float = 1.0) -> DepthFrame | None:
        return next(self._frames, None)

    def close(self) -> None:
        self._frames = iter(())


class SimulatedDepth:
    """Frames drawn by a function of the frame index (e.g. the capsule renderer), at a fixed rate."""

    def __init__(
        self,
        intrinsics: DepthIntrinsics,
        draw: Callable[[int], np.ndarray],
        fps: float = 30.0,
        frames: int | None = None,
    ):
        self.intrinsics, self._draw, self.fps, self._frames = intrinsics, draw, fps, frames
        self._index = 0

    def read(self, timeout: float = 1.0) -> DepthFrame | None:
        if self._frames is not None and self._index >= self._frames:
            return None
        frame = DepthFrame(self._draw(self._index), self.intrinsics, self._index / self.fps, self._index)
        self._index += 1
        return frame

    def close(self) -> None:
        self._frames = self._index


class RealSenseDepth:
    """An Intel RealSense depth camera (D400 series and alike) through `pyrealsense2`."""

    def __init__(self, width: int = 640, height: int = 480, fps: int = 30, serial: str | None = None):
        try:
            import pyrealsense2 as rs  # the SDK is optional and heavy
        except ImportError as exc:
            raise DepthCameraError("the RealSense driver is not installed: pip install 'taiso[depth]'") from exc
        if len(rs.context().query_devices()) == 0:
            raise DepthCameraError("no RealSense depth camera is connected")
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        self._rs, self._pipeline = rs, rs.pipeline()
        try:
            profile = self._pipeline.start(config)
        except RuntimeError as exc:
            raise DepthCameraError(f"the depth camera did not start: {exc}") from exc
        stream = profile.get_stream(rs.stream.depth).as_video_stream_profile()
        k = stream.get_intrinsics()
        self.intrinsics = DepthIntrinsics(k.width, k.height, k.fx, k.fy, k.ppx, k.ppy)
        # millimetres: the sensor's depth unit is usually 1 mm, but not on every model
        self._scale = profile.get_device().first_depth_sensor().get_depth_scale() * 1000.0
        self._index = 0

    def read(self, timeout: float = 1.0) -> DepthFrame | None:
        ok, frames = self._pipeline.try_wait_for_frames(int(timeout * 1000))
        if not ok:
            return None
        depth = frames.get_depth_frame()
        image = np.asanyarray(depth.get_data())
        if self._scale != 1.0:
            image = np.clip(image * self._scale, 0, 65535).astype(np.uint16)
        self._index += 1
        return DepthFrame(image, self.intrinsics, depth.get_timestamp() / 1000.0, self._index - 1)

    def close(self) -> None:
        self._pipeline.stop()
