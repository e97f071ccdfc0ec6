"""Estimate every person of a keypoint stream (the core of `taiso estimate`).

One camera (or `--single-view`): each (camera, person id) gets its own PersonPipeline; a person
without an id is numbered by its position in the frame's list. Two or more cameras: the multi-view
estimator of `multiview/` (every camera that calibrates) with the monocular pipeline on the
reference camera as its fall-back. Output records follow
docs/estimate-output.md.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from server.estimation.body_measures import BodyMeasures
from server.estimation.keypoints import ARM_JOINTS, SIDES
from server.estimation.multiview.estimate import MultiviewConfig, MultiviewIssue, MultiviewRecord, estimate_multiview
from server.estimation.multiview.focal import FocalPrior
from server.estimation.optimisers import SSGAConfig
from server.estimation.output_smoothing import DEFAULT_HALF_WINDOW, smooth_records
from server.estimation.pipeline import PersonPipeline, PipelineConfig, PoseEvent
from server.estimation.poses import classify
from server.protocol.stream import (
    FrameLine,
    LineIssue,
    Stream,
    StreamHeader,
    keypoint_array,
    keypoint_problem,
    world_array,
)

JOINT_NAMES = ("shoulder", "elbow", "wrist")


@dataclass
class EstimationOptions:
    ssga: SSGAConfig = field(default_factory=SSGAConfig)
    projection: str = "auto"  # "orthographic", "perspective" (needs intrinsics) or "auto"
    template: str | None = None  # DTW-SSGA guide
    seed: int = 0
    body: BodyMeasures | None = None  # the subject's measures: the scale of multi-camera self-calibration
    person: int | None = None  # the subject of multi-camera self-calibration; None: seen longest and largest
    trunk_frame: bool = True  # one camera: the person's axes from the pose model's trunk (ArmTracker)
    smooth: float = DEFAULT_HALF_WINDOW  # one camera: seconds either side of the centred average (0: off)
    facing_guard: bool = True  # one camera: mirror back the pose model's too-fast front/back flips (facing.py)


def phone_intrinsics(width: int, height: int) -> tuple[float, float, float, float]:
    """A typical phone camera's (fx, fy, cx, cy) for an image that declares none: the focal
    prior's centre (0.68 x the diagonal, `multiview.focal.FocalPrior`) at the image centre. A
    pinhole model with it beats the orthographic one on the shared recording (issue 15, round 3):
    the people there are 10-16 degrees off the optical axis, which an orthographic fit reads as
    a tilt of every segment with depth."""
    f = FocalPrior().focal(width, height)
    return f, f, 0.5 * width, 0.5 * height


def _round(a: np.ndarray, digits: int) -> list:
    return np.round(a, digits).tolist()


def event_record(camera: str, frame: int, person: int, event: PoseEvent) -> dict:
    rec: dict = {"camera": camera, "frame": frame, "t": event.t, "person": person, "status": event.status}
    if event.status == "calibrating":
        rec["calibration_progress"] = round(event.calibration_progress, 3)
    if event.angles is not None:
        rec["angles"] = {side: _round(event.angles[s], 5) for s, side in enumerate(SIDES)}
        if event.joints3d is not None:  # the pipeline's events have them; simulated ones do not
            rec["joints3d"] = {
                f"{side}_{joint}": _round(event.joints3d[s, j], 2)
                for s, side in enumerate(SIDES) for j, joint in enumerate(JOINT_NAMES)
            }  # fmt: skip
        rec["pose"] = event.pose
        rec["pose_confidence"] = round(event.pose_confidence, 3)
    if event.body_source is not None:
        rec["body_source"] = event.body_source
    if event.problem:
        rec["problem"] = event.problem
    return rec


class StreamEstimator:
    def __init__(self, header: StreamHeader, options: EstimationOptions | None = None):
        self.header = header
        self.options = options or EstimationOptions()
        self.cameras = {c.id: c for c in header.cameras}
        self.pipelines: dict[tuple[str, int], PersonPipeline] = {}
        if self.options.projection == "perspective" and any(c.intrinsics is None for c in header.cameras):
            raise ValueError("perspective projection needs intrinsics for every camera in the header")

    def pipeline(self, camera: str, person: int) -> PersonPipeline:
        key = (camera, person)
        if key not in self.pipelines:
            cam = self.cameras[camera]
            k = cam.intrinsics if self.options.projection in ("auto", "perspective") else None
            intrinsics = (k.fx, k.fy, k.cx, k.cy) if k is not None else None
            if intrinsics is None and self.options.projection == "auto":
                intrinsics = phone_intrinsics(cam.width, cam.height)
            config = PipelineConfig(ssga=self.options.ssga, trunk_frame=self.options.trunk_frame,
                                    intrinsics=intrinsics, facing_guard=self.options.facing_guard)  # fmt: skip
            seed = self.options.seed + 7919 * len(self.pipelines)
            self.pipelines[key] = PersonPipeline(config, seed=seed, template=self.options.template)
        return self.pipelines[key]

    def frame(self, line: FrameLine) -> list[dict]:
        out = []
        for index, person in enumerate(line.people):
            pid = person.id if person.id is not None else index
            problem = keypoint_problem(person)
            if problem is not None:
                out.append(
                    {
                        "camera": line.camera,
                        "frame": line.frame,
                        "t": line.t,
                        "person": pid,
                        "status": "bad_input",
                        "problem": "wrong_keypoint_count",
                        "detail": problem,
                    }
                )
                continue
            event = self.pipeline(line.camera, pid).push(keypoint_array(person), line.t, world_array(person))
            out.append(event_record(line.camera, line.frame, pid, event))
        return out


def estimate_lines(
    header: StreamHeader, lines: Iterable[FrameLine | LineIssue], options: EstimationOptions | None = None
) -> Iterator[dict | LineIssue]:
    """Records for every frame line, each tracking record averaged over its window
    (`output_smoothing`); LineIssues are passed through for the caller to report."""
    est = StreamEstimator(header, options)

    def raw() -> Iterator[dict | LineIssue]:
        for line in lines:
            if isinstance(line, LineIssue):
                yield line
            else:
                yield from est.frame(line)

    yield from smooth_records(raw(), est.options.smooth)


def multiview_record(item: MultiviewRecord) -> dict:
    """An output record (docs/estimate-output.md) for a record of the multi-view estimator that
    has angles (estimate_all_views takes the others through the monocular pipeline)."""
    if item.angles is None:
        raise ValueError("multiview_record: the record has no angles")
    angles = item.angles
    rec: dict = {"camera": item.views[0], "frame": item.frame, "t": item.t, "person": item.person,
                 "status": "tracking", "views": list(item.views)}  # fmt: skip
    rec["angles"] = {side: _round(angles[s], 5) for s, side in enumerate(SIDES)}
    if item.points3d is not None:
        arms = item.points3d[ARM_JOINTS]  # (2 sides, 3 joints, 3), reference camera's frame, metres
        origin = 0.5 * (arms[0, 0] + arms[1, 0])
        rec["joints3d"] = {f"{side}_{joint}": _round(arms[s, j] - origin, 4)
                           for s, side in enumerate(SIDES) for j, joint in enumerate(JOINT_NAMES)}  # fmt: skip
        rec["units"] = "m"
    pose, confidence, _ = classify(angles)
    rec["pose"], rec["pose_confidence"] = pose, round(confidence, 3)
    replaced = int(item.replaced.sum())
    if replaced:
        rec["corrected_keypoints"] = replaced
    return rec


def estimate_all_views(
    stream: Stream, options: EstimationOptions | None = None, calibration: dict | None = None
) -> Iterator[dict | MultiviewIssue]:
    """Every camera of a multi-camera stream: the multi-view estimator (correction, triangulation,
    angles against every view that saw the person), and where it gives no angles (no camera
    calibrated for 3D) the monocular pipeline on the reference camera's corrected keypoints."""
    options = options or EstimationOptions()
    fallback = StreamEstimator(stream.header, options)
    config = MultiviewConfig(ssga=options.ssga, seed=options.seed, body=options.body, person=options.person)
    for item in estimate_multiview(stream, config, calibration):
        if isinstance(item, MultiviewIssue):
            yield item
        elif item.angles is not None:
            yield multiview_record(item)
        else:
            xy = item.keypoints[0]
            triples = np.concatenate([xy, np.isfinite(xy).all(-1, keepdims=True).astype(float)], -1)
            event = fallback.pipeline(item.views[0], item.person).push(triples, item.t)
            yield event_record(item.views[0], item.frame, item.person, event)
