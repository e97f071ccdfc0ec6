"""Estimate every person of every camera in a keypoint stream (the core of `taiso estimate`).

Each (camera, person id) gets its own PersonPipeline; a person without an id is numbered by its
position in the frame's list. Output records follow docs/estimate-output.md.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from server.estimation.keypoints import SIDES
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig, PoseEvent
from server.protocol.stream import (
    FrameLine,
    LineIssue,
    StreamHeader,
    keypoint_array,
    keypoint_problem,
)

JOINT_NAMES = ("shoulder", "elbow", "wrist")


@dataclass
class EstimationOptions:
    ssga: SSGAConfig = field(default_factory=SSGAConfig)
    projection: str = "auto"  # "orthographic", "perspective" (needs intrinsics) or "auto"
    template: str | None = None  # DTW-SSGA guide
    seed: int = 0


def _round(a: np.ndarray, digits: int) -> list:
    return np.round(a, digits).tolist()


def event_record(camera: str, frame: int, person: int, event: PoseEvent) -> dict:
    rec: dict = {"camera": camera, "frame": frame, "t": event.t, "person": person, "status": event.status}
    if event.status == "calibrating":
        rec["calibration_progress"] = round(event.calibration_progress, 3)
    if event.angles is not None:
        rec["angles"] = {side: _round(event.angles[s], 5) for s, side in enumerate(SIDES)}
        rec["joints3d"] = {
            f"{side}_{joint}": _round(event.joints3d[s, j], 2)
            for s, side in enumerate(SIDES) for j, joint in enumerate(JOINT_NAMES)
        }  # fmt: skip
        rec["pose"] = event.pose
        rec["pose_confidence"] = round(event.pose_confidence, 3)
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
            use_k = cam.intrinsics is not None and self.options.projection in ("auto", "perspective")
            k = cam.intrinsics
            config = PipelineConfig(ssga=self.options.ssga,
                                    intrinsics=(k.fx, k.fy, k.cx, k.cy) if use_k else None)  # fmt: skip
            seed = self.options.seed + 7919 * len(self.pipelines)
            self.pipelines[key] = PersonPipeline(config, seed=seed, template=self.options.template)
        return self.pipelines[key]

    def frame(self, line: FrameLine) -> list[dict]:
        out = []
        for index, person in enumerate(line.people):
            pid = person.id if person.id is not None else index
            problem = keypoint_problem(person)
            if problem is not None:
                out.append({"camera": line.camera, "frame": line.frame, "t": line.t, "person": pid,
                            "status": "bad_input", "problem": "wrong_keypoint_count", "detail": problem})
                continue
            event = self.pipeline(line.camera, pid).push(keypoint_array(person), line.t)
            out.append(event_record(line.camera, line.frame, pid, event))
        return out


def estimate_lines(header: StreamHeader, lines: Iterable[FrameLine | LineIssue],
                   options: EstimationOptions | None = None) -> Iterator[dict | LineIssue]:
    """Records for every frame line; LineIssues are passed through for the caller to report."""
    est = StreamEstimator(header, options)
    for line in lines:
        if isinstance(line, LineIssue):
            yield line
        else:
            yield from est.frame(line)
