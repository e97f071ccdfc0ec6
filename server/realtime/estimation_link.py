"""The server's door to `server/estimation/`: per-player pipelines, templates, the JPEG detector.

The detector is resolved lazily so that a server without built detector models still runs (phones
then send keypoints; camera pictures get a clear error).
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from server.estimation.body_measures import BodyMeasures
from server.estimation.pipeline import REALTIME_SSGA, PersonPipeline, PipelineConfig
from server.estimation.stream_estimation import phone_intrinsics
from server.estimation.templates import list_templates
from server.protocol.stream import CameraInfo

log = logging.getLogger(__name__)


class Pipeline(Protocol):
    @property
    def calibration(self) -> Any: ...  # server.estimation.calibration.BodyCalibration once the T-pose is done

    @property
    def measured(self) -> Any: ...  # (BodyCalibration, "tpose" | "stream") worth storing, or None

    def push(
        self, keypoints: np.ndarray, t: float, world: np.ndarray | None = None
    ) -> Any: ...  # world: (17, 3) pose-model 3D landmarks
    def recalibrate(self) -> None: ...
    def use_measures(self, measures: BodyMeasures) -> None: ...


PipelineFactory = Callable[[str | None, int, CameraInfo], Pipeline]


def realtime_pipeline(template: str | None, seed: int, camera: CameraInfo) -> Pipeline:
    """A pipeline with the real-time optimiser budget and a pinhole camera: the phone's declared
    intrinsics, else a typical phone's (as `taiso estimate` does; docs/estimation.md)."""
    k = camera.intrinsics
    intrinsics = phone_intrinsics(camera.width, camera.height) if k is None else (k.fx, k.fy, k.cx, k.cy)
    config = PipelineConfig(ssga=REALTIME_SSGA, intrinsics=intrinsics)
    return PersonPipeline(config, seed=seed, template=template)


def exercise_templates() -> list[str]:
    """Templates an exercise session can follow (movements and held poses)."""
    return list_templates()


class PictureError(ValueError):
    """A camera picture the detector could not use; `code` is the detector's machine code."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


class FrameDetectors:
    """The 2D detector for camera pictures: one `Detector` per camera stream (it tracks people
    between that stream's frames). `available` is False, with `reason`, when the detector models
    are not built; then phones are told to send keypoints instead."""

    def __init__(self, model: str = "full") -> None:
        self._model = model
        self._checked = False
        self.reason: str | None = None

    @property
    def available(self) -> bool:
        if not self._checked:
            self._checked = True
            try:
                self.for_stream()
            except Exception as exc:  # missing module or unbuilt models: degrade, never crash
                self.reason = f"{type(exc).__name__}: {exc}"
                log.warning("frame detector unavailable: %s", self.reason)
        return self.reason is None

    def for_stream(self) -> Any:
        module = importlib.import_module("server.estimation.detector")
        return module.Detector(model=self._model, threads=1)


def detect_people(detector: Any, jpeg: bytes) -> list[np.ndarray]:
    """(17, 3) keypoints of everyone the stream's detector sees in the picture."""
    try:
        people = detector.detect(jpeg)
    except ValueError as exc:  # the detector's FrameError: undecodable, too large, ...
        raise PictureError(getattr(exc, "code", "frame.unreadable"), str(exc)) from None
    return [np.asarray(p.keypoints, dtype=float) for p in people]


def warm_up(factory: PipelineFactory) -> None:
    """Run a throwaway pipeline through a T-pose and a DTW once, so that compiling (or loading)
    the numerical kernels does not stall the first session for seconds. The second half of the
    frames carries world landmarks, as an on-phone capture sends them: their trunk-frame and
    depth-prior kernels compile here too, not at an on-phone player's first frame."""
    from server.estimation import synthetic
    from server.estimation.dtw import dtw

    camera = synthetic.Camera()
    rendered = synthetic.render(synthetic.tpose_lead_in(synthetic.REST_ANGLES, hold_s=3.0), [camera])
    hips = rendered.joints_world[:, [11, 12]].mean(1, keepdims=True)
    world = camera.to_camera(rendered.joints_world) - camera.to_camera(hips)  # hip-centred, camera axes
    templates = exercise_templates()
    pipeline = factory(templates[0] if templates else None, 0, camera.info())
    half = len(world) // 2
    for i, kp in enumerate(rendered.keypoints[0]):
        pipeline.push(kp, i / 30.0, world[i] if i >= half else None)
    dtw(np.zeros((3, 2, 4)), np.ones((4, 2, 4)))


def calibration_record(calibration: Any, camera: CameraInfo, source: str = "tpose") -> dict:
    """A participant's body calibration as stored (limb lengths in the camera's pixels; source
    "tpose", or "stream" for limbs measured from the person's movement)."""
    return {
        "upper_arm": [float(v) for v in calibration.upper_arm],
        "forearm": [float(v) for v in calibration.forearm],
        "shoulder_width": float(calibration.shoulder_width),
        "frames": int(calibration.frames),
        "units": "pixels",
        "source": source,
        "camera": camera.model_dump(exclude_none=True),
    }


def measures_from_record(record: Any) -> BodyMeasures | None:
    """The stored calibration as the person's proportions for the next session (any camera or
    distance: only the ratios carry over); None for a missing or unusable record."""
    try:
        upper = float(np.mean(record["upper_arm"]))
        fore = float(np.mean(record["forearm"]))
        return BodyMeasures.from_lengths(upper, fore, float(record["shoulder_width"]))
    except (TypeError, KeyError, ValueError):
        return None
