"""Synthetic keypoint streams: render any arm-angle trajectory into one or more cameras.

Body model (metres, a typical older adult): shoulder width 0.38, upper arm 0.30, forearm 0.25;
the head, hips and legs are fixed relative to the shoulders (only the arms move). The person stands
facing camera 0 with the shoulder midpoint at `position` in world coordinates (x right, y down,
z away from camera 0). Cameras are pinhole with intrinsics K and world-to-camera (R, t); the default
is the thesis's simulated camera (SPEC §7, eq. 4.23: fx = fy = 707.09, cx = cy = 601.88, an image of
1204 x 1204) about 2 m in front of the person at shoulder height.

Corruption, applied per joint and frame with a seeded generator: Gaussian pixel noise sigma, dropped
joints (confidence 0, coordinates NaN) and outliers (the joint moved by up to `outlier_px` in a
random direction, confidence kept high, as a detector's confident mistake).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from server.estimation.body_measures import BodyMeasures
from server.estimation.keypoints import JOINT, NUM_JOINTS
from server.estimation.kinematics import T_POSE, both_arms
from server.estimation.poses import REST_ANGLES
from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    Intrinsics,
    PersonKeypoints,
    StreamHeader,
)

THESIS_FOCAL = 707.09
THESIS_CENTRE = 601.88


@dataclass(frozen=True)
class Body:
    shoulder_width: float = 0.38
    upper_arm: float = 0.30
    forearm: float = 0.25

    @property
    def arm_length(self) -> float:
        return self.upper_arm + self.forearm

    def measures(self) -> BodyMeasures:
        """This body's limbs as measured (what a stored session or `--height` would give at best)."""
        return BodyMeasures(self.upper_arm, self.forearm, self.shoulder_width, "measured")

    def still_joints(self) -> dict[str, np.ndarray]:
        """Joints that do not move, relative to the shoulder midpoint (metres, y down)."""
        return {
            "nose": np.array([0.0, -0.22, -0.09]),
            "left_eye": np.array([0.035, -0.25, -0.07]), "right_eye": np.array([-0.035, -0.25, -0.07]),
            "left_ear": np.array([0.075, -0.23, 0.0]), "right_ear": np.array([-0.075, -0.23, 0.0]),
            "left_hip": np.array([0.15, 0.52, 0.0]), "right_hip": np.array([-0.15, 0.52, 0.0]),
            "left_knee": np.array([0.16, 0.97, -0.02]), "right_knee": np.array([-0.16, 0.97, -0.02]),
            "left_ankle": np.array([0.16, 1.40, 0.0]), "right_ankle": np.array([-0.16, 1.40, 0.0]),
        }  # fmt: skip


@dataclass(frozen=True)
class Camera:
    id: str = "cam0"
    fx: float = THESIS_FOCAL
    fy: float = THESIS_FOCAL
    cx: float = THESIS_CENTRE
    cy: float = THESIS_CENTRE
    width: int = 1204
    height: int = 1204
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))  # world -> camera
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def to_camera(self, world: np.ndarray) -> np.ndarray:
        return world @ self.rotation.T + self.translation

    def project(self, world: np.ndarray) -> np.ndarray:
        c = self.to_camera(world)
        return np.stack([self.fx * c[..., 0] / c[..., 2] + self.cx, self.fy * c[..., 1] / c[..., 2] + self.cy], -1)

    def info(self) -> CameraInfo:
        return CameraInfo(
            id=self.id,
            width=self.width,
            height=self.height,
            intrinsics=Intrinsics(fx=self.fx, fy=self.fy, cx=self.cx, cy=self.cy),
        )


def rotation_y(degrees: float) -> np.ndarray:
    a = np.deg2rad(degrees)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1.0, 0], [-np.sin(a), 0, np.cos(a)]])


def second_view(yaw_degrees: float = 15.0, distance: float = 2.0, camera_id: str = "cam1") -> Camera:
    """A second phone ~15 degrees rotated about the vertical, looking at the person (SPEC §7)."""
    # Place the camera centre on a circle about the person so that, looking at them, its optical
    # axis is turned by yaw_degrees from camera 0's.
    a = np.deg2rad(yaw_degrees)
    centre = np.array([distance * np.sin(a), 0.0, distance - distance * np.cos(a)])
    r = rotation_y(yaw_degrees)
    return Camera(id=camera_id, rotation=r, translation=-r @ centre)


PHONE_SIZE = (720, 1280)  # portrait 720p: a phone held upright to see a standing person


def phone_pair(ratios: tuple[float, float], yaw: float = 15.0, distance: float = 3.0,
               size: tuple[int, int] = PHONE_SIZE) -> list[Camera]:  # fmt: skip
    """Two portrait phones, f = ratio x the image diagonal, both aimed at the person `distance` m
    in front of camera 0 (their optical axes meet there: the degenerate case for focal lengths
    from F); camera 1 turned `yaw` about the person on that circle and 0.3 m lower."""
    w, h = size
    f0, f1 = (r * float(np.hypot(w, h)) for r in ratios)
    side = second_view(yaw, distance=distance)
    return [
        Camera(fx=f0, fy=f0, width=w, height=h, cx=w / 2, cy=h / 2),
        Camera(id="cam1", fx=f1, fy=f1, width=w, height=h, cx=w / 2, cy=h / 2, rotation=side.rotation,
               translation=side.translation + [0, 0.3, 0]),
    ]  # fmt: skip


@dataclass
class Rendered:
    keypoints: np.ndarray  # (cameras, T, 17, 3) corrupted [x, y, confidence]
    clean: np.ndarray  # (cameras, T, 17, 2) exact projections
    arms_world: np.ndarray  # (T, 2, 3, 3) ground truth arm joints, world metres
    outlier: np.ndarray  # (cameras, T, 17) which joints were made outliers
    dropped: np.ndarray  # (cameras, T, 17)
    joints_world: np.ndarray  # (T, 17, 3) every joint, world metres


def render(
    angles: np.ndarray,
    cameras: list[Camera] | None = None,
    body: Body | None = None,
    position: tuple[float, float, float] = (0.0, 0.0, 2.0),
    noise_px: float = 0.0,
    drop_rate: float = 0.0,
    outlier_rate: float = 0.0,
    outlier_px: float = 80.0,
    seed: int = 0,
) -> Rendered:
    """Render an arm trajectory (T, 2, 4) to COCO-17 keypoints in every camera."""
    cameras = cameras or [Camera()]
    body = body or Body()
    rng = np.random.default_rng(seed)
    angles = np.asarray(angles, dtype=float)
    t = len(angles)
    lengths = np.broadcast_to([body.upper_arm, body.upper_arm], (t, 2))
    arms = both_arms(angles, lengths, np.broadcast_to([body.forearm, body.forearm], (t, 2)),
                     np.full(t, body.shoulder_width)) + np.asarray(position)  # fmt: skip
    world = np.zeros((t, NUM_JOINTS, 3))
    for name, offset in body.still_joints().items():
        world[:, JOINT[name]] = np.asarray(position) + offset
    for s, side in enumerate(("left", "right")):
        for j, joint in enumerate(("shoulder", "elbow", "wrist")):
            world[:, JOINT[f"{side}_{joint}"]] = arms[:, s, j]
    clean = np.stack([cam.project(world) for cam in cameras])
    noisy = clean + rng.normal(0.0, noise_px, clean.shape) if noise_px > 0 else clean.copy()
    shape = clean.shape[:3]
    outlier = rng.random(shape) < outlier_rate
    direction = rng.uniform(0, 2 * np.pi, shape)
    radius = rng.uniform(0.3 * outlier_px, outlier_px, shape)
    shift = np.stack([np.cos(direction), np.sin(direction)], -1) * radius[..., None]
    noisy = np.where(outlier[..., None], noisy + shift, noisy)
    dropped = rng.random(shape) < drop_rate
    conf = np.where(dropped, 0.0, rng.uniform(0.7, 1.0, shape))
    noisy[dropped] = np.nan
    return Rendered(np.concatenate([noisy, conf[..., None]], -1), clean, arms, outlier & ~dropped, dropped, world)


def to_stream(
    people: list[Rendered], cameras: list[Camera], fps: float = 30.0, meta: dict | None = None
) -> tuple[StreamHeader, list[FrameLine]]:
    """Stream objects for rendered people (ids 0, 1, ...), camera frames interleaved by time."""
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=fps,
                          cameras=[c.info() for c in cameras], meta=meta or {})  # fmt: skip
    frames = []
    for i in range(min(p.keypoints.shape[1] for p in people)):
        for c, cam in enumerate(cameras):
            seen = []
            for pid, person in enumerate(people):
                kps = person.keypoints[c, i]
                triples = [[None if not np.isfinite(v) else round(float(v), 3) for v in kp] for kp in kps]
                seen.append(PersonKeypoints(id=pid, keypoints=triples))
            frames.append(FrameLine(camera=cam.id, t=round(i / fps, 6), frame=i, people=seen))
    return header, frames


def tpose_lead_in(first: np.ndarray, hold_s: float = 2.0, move_s: float = 1.0, fps: float = 30.0) -> np.ndarray:
    """A T-pose held for `hold_s` (for calibration), then a smooth move into `first` (2, 4)."""
    hold = np.repeat(T_POSE[None], int(round(hold_s * fps)), axis=0)
    n = int(round(move_s * fps))
    u = (0.5 - 0.5 * np.cos(np.pi * (np.arange(1, n + 1) / (n + 1))))[:, None, None]
    return np.concatenate([hold, T_POSE * (1 - u) + np.asarray(first) * u])


def throw_swing(
    peak_rad_s: float,
    aim_rad: float = 0.0,
    arm: str = "right",
    fps: float = 30.0,
    back_rad: float = 0.6,
    forward_rad: float = 0.9,
    before_s: float = 0.5,
    after_s: float = 0.8,
) -> np.ndarray:
    """An underarm boccia throw (T, 2, 4) from rest and back to rest: the arm swings back (theta2
    down, 0.8 s), then forward past the body with the peak angular velocity `peak_rad_s` (the
    boccia rules' `ThrowParams.peak_for(strength)` gives the one they read as a strength), and over
    the first half of the forward swing changes theta3 by `aim_rad` (+ = the player's left on either
    arm, as the rules read it)."""
    peak = float(peak_rad_s)
    travel, h = back_rad + forward_rad, 1.0 / fps
    # a cosine ease of `travel` over D s sampled every h peaks, in central differences centred on its
    # middle, at travel * sin(pi h / D) / (2 h): choose D for that to be `peak`, the middle on a frame
    swing_s = np.pi * h / np.arcsin(min(1.0, 2 * h * peak / travel))
    middle = round((before_s + 0.8 + swing_s / 2) * fps) / fps
    start = middle - swing_s / 2
    a = 0 if arm == "left" else 1
    out_to_side = 0.35 if a == 0 else -0.35  # the arm a little out, so either aim fits theta3's range

    def ease(u: np.ndarray) -> np.ndarray:
        return 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))

    t = np.arange(int(round((start + swing_s + after_s) * fps)) + 1) / fps
    out = np.repeat(REST_ANGLES[None], len(t), axis=0).astype(float)
    back = ease((t - before_s) / (start - before_s))
    home = 1.0 - ease((t - start - swing_s) / after_s)
    out[:, a, 1] = (-back_rad * back + travel * ease((t - start) / swing_s)) * home
    aim = aim_rad * ease(2 * (t - start) / swing_s)
    out[:, a, 2] = REST_ANGLES[a, 2] + (out_to_side * back + aim) * home
    return out


def scaled_motion(angles: np.ndarray, scale: float) -> np.ndarray:
    """The trajectory (T, 2, 4) with every angle's excursion from its first posture times `scale`:
    the same exercise done with a smaller (scale < 1) or wider range of motion."""
    angles = np.asarray(angles, dtype=float)
    return angles[0] + scale * (angles - angles[0])


def throwing_trajectory(swings: list[tuple[float, float, str]], gap_s: float = 1.0, fps: float = 30.0) -> np.ndarray:
    """A player who calibrates (T-pose lead-in), then makes each (peak_rad_s, aim, arm) swing with
    `gap_s` at rest between them: the input of a recorded boccia stream."""
    rest = np.repeat(REST_ANGLES[None], int(round(gap_s * fps)), axis=0)
    parts = [tpose_lead_in(REST_ANGLES, fps=fps), rest]
    for peak, aim, arm in swings:
        parts += [throw_swing(peak, aim, arm, fps), rest]
    return np.concatenate(parts)
