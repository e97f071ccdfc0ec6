"""Per-person estimation pipeline: keypoints in, pose events out.

Tracking starts on the first frame that shows a shoulder and an arm segment: each frame the arm
angles (SSGA, or DTW-SSGA when following a template), the 3D arm joints, the classified
calisthenics pose. The limb lengths come from the best source available, best first: a T-pose
held in this stream (measured in its pixels), lengths estimated from the stream scaled by the
person's stored `BodyMeasures` (a measurement, the height), or the stream with the population's
proportions; `body_source` says which ("tpose", "measured", "height", "stream"). A T-pose is
guidance, never a gate: it is watched for all along and replaces the estimate once held.
"calibrating" is left for frames before any length could be measured. Bad input never raises:
the event says what was wrong (`problem`, a stable code) and the state is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from server.estimation.arm_tracker import ArmTracker
from server.estimation.body_measures import BodyMeasures
from server.estimation.calibration import BodyCalibration, CalibrationError, TPoseCalibrator
from server.estimation.dtw import OpenEndAligner, dtw
from server.estimation.facing import CLEAR_FACING, FacingGuard, facing, mirrored_sides
from server.estimation.keypoints import NUM_JOINTS, Keypoints2D
from server.estimation.optimisers import SSGA, SSGAConfig
from server.estimation.poses import classify
from server.estimation.projection import Orthographic, Perspective
from server.estimation.stream_body import StreamBody
from server.estimation.templates import Template, load_template

# A budget that keeps 16 phones at 30 frames/s within two cores; the thesis budget is the default
# of SSGAConfig (300 agents, 900 iterations) and is what `taiso estimate` uses offline.
REALTIME_SSGA = SSGAConfig(agents=100, iterations=250)
# Tracking starts near arms hanging relaxed (how people stand in front of a camera); the SSGA's
# re-seeded agents find any other posture within a few frames.
START_POSTURE = np.array([[0.0, 0.0, 0.1, 0.05], [0.0, 0.0, -0.1, -0.05]])


@dataclass
class PipelineConfig:
    ssga: SSGAConfig = field(default_factory=SSGAConfig)
    calibration_frames: int = 30  # 1 s at 30 fps of accepted T-pose frames
    # below this a keypoint is unseen; not the multi-view gate: one camera has no other view to
    # repair an unsure arm, and fitting it beats holding its angles (docs/estimation.md)
    min_confidence: float = 0.2
    intrinsics: tuple[float, float, float, float] | None = None  # fx, fy, cx, cy -> perspective
    trunk_frame: bool = True  # the arm model in the person's axes from the pose model's trunk, where given
    facing_guard: bool = True  # left/right labels mirrored back where the facing flips faster than a turn


@dataclass
class PoseEvent:
    t: float
    status: str  # "calibrating" | "tracking" | "no_person" | "bad_input"
    calibration_progress: float
    angles: np.ndarray | None = None  # (2, 4) radians, left then right, SPEC §2 order
    joints3d: np.ndarray | None = None  # (2, 3, 3) shoulder/elbow/wrist about the shoulder midpoint
    pose: str | None = None
    pose_confidence: float = 0.0
    problem: str | None = None
    keypoints: np.ndarray | None = None  # (17, 3) the 2D input as used: masked joints are NaN
    body_source: str | None = None  # where the limb lengths came from (module docstring)


def keypoint_problem(keypoints: np.ndarray) -> str | None:
    if keypoints.shape != (NUM_JOINTS, 3):
        return "wrong_keypoint_count"
    return None


class PersonPipeline:
    """One person seen by one camera."""

    def __init__(self, config: PipelineConfig | None = None, seed: int = 0, template: str | None = None,
                 body: BodyMeasures | None = None):  # fmt: skip
        self.config = config or PipelineConfig()
        c = self.config
        projection = Perspective(*c.intrinsics) if c.intrinsics else Orthographic()
        self.tracker = ArmTracker(1, SSGA(c.ssga, seed=seed), projection, start=START_POSTURE,
                                  trunk_frame=c.trunk_frame)  # fmt: skip
        self.calibrator = TPoseCalibrator(c.calibration_frames)
        self.facing_guard = FacingGuard() if c.facing_guard else None
        self.calibration: BodyCalibration | None = None  # a held T-pose (or one given)
        self.stream_body = StreamBody(body)
        self.template: Template | None = load_template(template) if template else None
        self.aligner = OpenEndAligner(self.template.angles) if self.template else None
        self.trajectory: list[np.ndarray] = []
        self.times: list[float] = []
        self.last_t = -math.inf
        self.aligned_index = 0

    def calibrate_with(self, calibration: BodyCalibration) -> None:
        """Use a calibration in this camera's pixels (e.g. a T-pose of the same set-up)."""
        self.calibration = calibration

    def use_measures(self, measures: BodyMeasures) -> None:
        """The person's stored body measures (their proportions) for the stream's estimate."""
        self.stream_body = StreamBody(measures)

    @property
    def body_source(self) -> str | None:
        if self.calibration is not None:
            return "tpose"
        return self.stream_body.source if self.stream_body.calibration is not None else None

    @property
    def lengths(self) -> BodyCalibration | None:
        """The lengths in use (best source first), None before any could be measured."""
        return self.calibration or self.stream_body.calibration

    @property
    def measured(self) -> tuple[BodyCalibration, str] | None:
        """Lengths this stream measured (a T-pose, or limbs seen at their full length), worth
        keeping for the person's next session, with their source; None when only a prior."""
        if self.calibration is not None:
            return self.calibration, "tpose"
        if self.stream_body.calibration is not None and self.stream_body.observed:
            return self.stream_body.calibration, "stream"
        return None

    def recalibrate(self) -> None:
        """Measure the person afresh (e.g. someone else stands in front of the camera)."""
        self.calibration = None
        self.calibrator = TPoseCalibrator(self.config.calibration_frames)
        self.stream_body.reset()
        self.tracker.restart()
        if self.facing_guard is not None:
            self.facing_guard.reset()

    def _steps(self, t: float) -> int:
        """Template frames spanned by the time since the last estimated frame."""
        return max(1, round((t - self.times[-1]) * self.template.fps)) if self.times and self.template else 1

    def _guide(self, t: float) -> np.ndarray | None:
        """DTW-SSGA's template step for the time elapsed since the last frame (eq. 3.44)."""
        if self.template is None or not self.trajectory:
            return None
        tpl = self.template.angles
        steps = self._steps(t)
        m = self.aligned_index
        nxt = min(m + steps, len(tpl) - 1)
        return (tpl[nxt] - tpl[m])[None]

    def push(self, keypoints: np.ndarray, t: float, world: np.ndarray | None = None) -> PoseEvent:
        """One frame: keypoints (17, 3) pixel triples; world (17, 3) the pose model's 3D landmarks
        (NaN where unknown), a depth prior when `SSGAConfig.prior_world` > 0."""
        progress = self.calibrator.progress if self.calibration is None else 1.0
        keypoints = np.asarray(keypoints, dtype=float)
        problem = keypoint_problem(keypoints)
        if problem is None and not math.isfinite(t):
            problem = "bad_timestamp"
        if problem is None and t <= self.last_t:
            problem = "out_of_order"
        if problem is not None:
            return PoseEvent(t, "bad_input", progress, problem=problem)
        faces = facing(keypoints, self.config.min_confidence)
        if self.facing_guard is not None and self.facing_guard.check(faces, t):  # the model's front/back flip
            keypoints, world = mirrored_sides(keypoints, world)
            faces = -faces
        kp = Keypoints2D.from_triples(keypoints, self.config.min_confidence)
        seen = np.concatenate([kp.xy, kp.confidence[:, None]], -1)
        if not kp.visible[[5, 6]].any():
            return PoseEvent(t, "no_person", progress, problem="no_shoulders", keypoints=seen)
        self.last_t = t
        tpose_problem = None
        if self.calibration is None:
            try:
                self.calibration = self.calibrator.push(kp)
                tpose_problem = self.calibrator.last_problem
            except CalibrationError as exc:
                tpose_problem = exc.code
            self.stream_body.push(kp)
        lengths = self.lengths
        if lengths is None:
            return PoseEvent(t, "calibrating", progress, problem=tpose_problem or "body_not_measured",
                             keypoints=seen, body_source=None)  # fmt: skip
        world = None if world is None or np.shape(world) != (NUM_JOINTS, 3) else np.asarray(world, float)[None]
        dt = t - self.times[-1] if self.times else None
        frame = self.tracker.step(_batch(kp), [lengths], self._guide(t), world, dt)
        source = self.body_source
        if not frame.shoulders_ok[0]:
            return PoseEvent(t, "no_person", 1.0, problem="no_shoulders", keypoints=seen, body_source=source)
        angles = frame.angles[0]
        if self.aligner is not None:
            self.aligned_index = self.aligner.push(angles, self._steps(t))
        self.trajectory.append(angles)
        self.times.append(t)
        pose, confidence, _ = classify(angles)
        problem = None if frame.estimated[0].all() else "arm_not_visible"
        if problem is None and faces <= -CLEAR_FACING:
            # the person's back (after the guard, not the model's flip): one camera is least sure
            # of the angles there (docs/estimation.md, issue 15 round 5); the phone asks them to turn
            problem = "facing_away"
        return PoseEvent(t, "tracking", 1.0, angles, frame.joints3d[0], pose, confidence, problem, seen, source)

    def score(self, template: str) -> float:
        """DTW between the trajectory so far and a template (lower is better)."""
        if not self.trajectory:
            raise ValueError("nothing estimated yet")
        return dtw(np.array(self.trajectory), load_template(template).angles)


def _batch(kp: Keypoints2D) -> Keypoints2D:
    return Keypoints2D(kp.xy[None], kp.confidence[None], kp.visible[None])
