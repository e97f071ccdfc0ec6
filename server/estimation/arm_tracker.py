"""Both arms of N people per frame, estimated together by one batched optimiser.

Lane 2*i + s is person i's arm s (0 left, 1 right). A lane whose elbow and wrist are both masked
is inactive this frame (its tracked state is kept); a missing shoulder is replaced by the other
shoulder offset by the calibrated width, or by its last known position. Where the pose model's 3D
landmarks show the trunk, each person's arms are modelled in the person's own axes
(`trunk_frames`), not the camera's; the 3D joints come out in the camera's axes either way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from server.estimation.arm_kernels import ORTHOGRAPHIC, PERSPECTIVE
from server.estimation.arm_observation import ArmObservation, both_arm_points
from server.estimation.calibration import BodyCalibration
from server.estimation.keypoints import Keypoints2D
from server.estimation.kinematics import T_POSE
from server.estimation.optimisers import Optimiser
from server.estimation.projection import Orthographic, Perspective


@dataclass
class ArmFrame:
    angles: np.ndarray  # (N, 2, 4)
    joints3d: np.ndarray  # (N, 2, 3, 3) about each person's shoulder midpoint
    estimated: np.ndarray  # (N, 2) whether the arm was estimated from this frame
    shoulders_ok: np.ndarray  # (N,) whether a shoulder position was available


class ArmTracker:
    def __init__(self, people: int, optimiser: Optimiser, projection: Orthographic | Perspective | None = None,
                 joint_weights: tuple[float, float] = (1.0, 1.0), start: np.ndarray | None = T_POSE,
                 trunk_frame: bool = True):  # fmt: skip
        self.people = people
        self.start = start  # (2, 4) posture the search starts near, None: the whole joint range
        self.optimiser = optimiser
        self.projection = projection or Orthographic()
        self.joint_weights = np.asarray(joint_weights, dtype=float)
        self.last_shoulders = np.full((people, 2, 2), np.nan)
        self.angles = np.zeros((people, 2, 4))
        self.started = np.zeros(people, dtype=bool)  # tracking began
        self.estimated = np.zeros(2 * people, dtype=bool)  # lanes estimated in the previous step
        self.trunk_frame = trunk_frame
        self.frames = np.broadcast_to(np.eye(3), (people, 3, 3)).copy()  # camera <- person axes
        self.axes = np.full((people, 2, 3), np.nan)  # smoothed trunk axes (trunk_axes)

    def restart(self) -> None:
        """Forget everything tracked (after a recalibration)."""
        self.optimiser.reset()
        self.started[:] = False
        self.estimated[:] = False
        self.axes[:] = np.nan

    def _shoulders(self, kp: Keypoints2D, calib: list[BodyCalibration]) -> tuple[np.ndarray, np.ndarray]:
        arm, vis = kp.arm()
        sh = arm[:, :, 0].copy()  # (N, 2, 2)
        sv = vis[:, :, 0]
        width = np.array([c.shoulder_width for c in calib])
        for s, sign in ((0, 1.0), (1, -1.0)):
            fill = ~sv[:, s] & sv[:, 1 - s]
            sh[fill, s] = sh[fill, 1 - s] + np.stack([sign * width[fill], np.zeros(fill.sum())], -1)
        known = np.isfinite(sh).all(-1)
        sh = np.where(known[..., None], sh, self.last_shoulders)
        ok = np.isfinite(sh).all(-1).all(-1)
        self.last_shoulders = np.where(np.isfinite(sh), sh, self.last_shoulders)
        return sh, ok

    def observation(
        self,
        kp: Keypoints2D,
        calib: list[BodyCalibration],
        world: np.ndarray | None = None,
    ) -> tuple[ArmObservation, np.ndarray, np.ndarray]:
        arm, vis = kp.arm()
        n = self.people
        shoulders, ok = self._shoulders(kp, calib)
        target = np.nan_to_num(arm[:, :, 1:].reshape(2 * n, 2, 2))
        weight = (vis[:, :, 1:] * self.joint_weights).reshape(2 * n, 2).astype(float)
        lengths = np.stack([[c.upper_arm, c.forearm] for c in calib], 0).transpose(0, 2, 1).reshape(2 * n, 2)
        side = np.tile([0, 1], n)
        anchor = np.nan_to_num(shoulders.reshape(2 * n, 2))
        active = (weight.sum(-1) > 0) & np.repeat(ok, 2)
        b = 2 * n
        rot = np.broadcast_to(np.eye(3), (b, 1, 3, 3)).copy()
        if isinstance(self.projection, Perspective):
            p = self.projection
            trans = p.anchor_3d(anchor)[:, None]
            intr = np.broadcast_to([p.fx, p.fy, p.cx, p.cy], (b, 1, 4)).copy()
            mode = np.array([PERSPECTIVE])
        else:
            trans, intr, mode = np.zeros((b, 1, 3)), np.zeros((b, 1, 4)), np.array([ORTHOGRAPHIC])
        self.frames = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        if world is not None and isinstance(self.projection, Perspective):
            world = np.asarray(world, dtype=float) @ self.ray_axes(shoulders).swapaxes(-1, -2)
        if world is not None and self.trunk_frame:
            # smoothed over frames (a landmark's few cm of noise would turn the axes by degrees)
            raw = trunk_axes(world)
            seen = np.isfinite(raw)
            old = np.isfinite(self.axes)
            blend = (1 - AXES_GAIN) * self.axes + AXES_GAIN * raw
            self.axes = np.where(seen & old, blend, np.where(seen, raw, self.axes))
            self.frames = trunk_frames(self.axes)
            rot[:, 0] = np.repeat(self.frames, 2, axis=0)
        obs = ArmObservation(target[:, None], weight[:, None], lengths, side, rot, trans, anchor[:, None], intr, mode)
        if world is not None:
            obs.world, obs.world_ok = world_targets(world, lengths, np.repeat(self.frames, 2, axis=0))
        return obs, active, shoulders

    def ray_axes(self, shoulders: np.ndarray) -> np.ndarray:
        """(N, 3, 3) camera <- ray axes per person: the pose model's 3D landmarks come from a crop
        and are in its axes, whose z is the viewing ray through the person, not the optical axis
        (on the shared recording, turned onto the shoulders' ray, BlazePose's segments lie 12.0
        degrees (median) from the four-camera reference's instead of 14.1). Identity where the
        shoulders are unknown, and for an orthographic fit (it projects along its own z)."""
        p = self.projection
        if not isinstance(p, Perspective):
            return np.broadcast_to(np.eye(3), (len(shoulders), 3, 3)).copy()
        mid = shoulders.mean(axis=1)  # (N, 2) pixels, NaN where unknown
        ray = np.stack([(mid[:, 0] - p.cx) / p.fx, (mid[:, 1] - p.cy) / p.fy, np.ones(len(mid))], -1)
        ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
        out = np.broadcast_to(np.eye(3), (len(mid), 3, 3)).copy()
        for i, (x, y, z) in enumerate(ray):
            s = np.hypot(x, y)  # the sine of the ray's angle to the axis
            if np.isfinite(z) and s > 1e-12:  # Rodrigues: the axis z -> ray, about (-y, x, 0) / s
                k = np.array([[0.0, 0.0, x], [0.0, 0.0, y], [-x, -y, 0.0]])
                out[i] += k + k @ k * ((1.0 - z) / (s * s))
        return out

    def step(
        self,
        kp: Keypoints2D,
        calib: list[BodyCalibration],
        guide: np.ndarray | None = None,
        world: np.ndarray | None = None,
        dt: float | None = None,
    ) -> ArmFrame:
        """Estimate one frame. kp has leading shape (N,); guide (N, 2, 4) is DTW-SSGA's step;
        world (N, 17, 3) the pose model's 3D landmarks (NaN where it has none); dt the seconds
        since the previous step (None: one frame at 30 frames/s)."""
        obs, active, shoulders = self.observation(kp, calib, world)
        # The smoothness term compares with the previous step's estimate of lanes estimated then;
        # its weight is per frame at 30 frames/s and grows with the rate (a random walk's
        # variance grows with the time step), fading out over a gap of more than MAX_GAP_S.
        dt = SMOOTH_DT if dt is None or not np.isfinite(dt) or dt <= 0 else dt
        obs.previous = self.angles.reshape(-1, 4).copy()
        obs.previous_ok = (self.estimated & (dt <= MAX_GAP_S)) * (SMOOTH_DT / dt)
        begin = np.repeat(~self.started, 2) & active
        if begin.any():
            if self.start is not None:  # e.g. right after a T-pose calibration: start there
                self.optimiser.start_near(np.tile(self.start, (self.people, 1)), begin)
            self.started |= begin.reshape(-1, 2).any(-1)
        best = self.optimiser.solve(obs, None if guide is None else guide.reshape(-1, 4), active)
        angles = best.reshape(self.people, 2, 4)
        self.angles = np.where(active.reshape(-1, 2)[..., None], angles, self.angles)
        self.estimated = active.copy()
        l1 = np.array([c.upper_arm for c in calib])
        l2 = np.array([c.forearm for c in calib])
        arms = both_arm_points(self.angles, l1, l2) @ self.frames[:, None].swapaxes(-1, -2)  # camera axes
        mid = shoulders.mean(axis=1, keepdims=True)  # (N, 1, 2)
        offset = np.concatenate([shoulders - mid, np.zeros((self.people, 2, 1))], -1)
        joints = arms + offset[:, :, None, :]
        ok = np.isfinite(shoulders).all(-1).all(-1)
        return ArmFrame(self.angles.copy(), joints, active.reshape(-1, 2), ok)


AXES_GAIN = 0.2  # per frame: the trunk axes' exponential smoothing (a time constant of ~5 frames)
MAX_TILT_DEG = 90.0  # a trunk not pointing down in the image (level, or hips above shoulders) is not used
SMOOTH_DT = 1.0 / 30.0  # the frame interval the smoothness weight is given for
MAX_GAP_S = 0.5  # no smoothness term after a longer gap: the arm may be anywhere by then

ARM_INDEX = np.array([[5, 7, 9], [6, 8, 10]])  # COCO-17 shoulder, elbow, wrist per side
DECISIVE_DEPTH = 0.3  # share of a segment's length along the camera axis for the model's depth to count


def trunk_axes(world: np.ndarray) -> np.ndarray:
    """(N, 2, 3) each person's trunk down (shoulder midpoint to hip midpoint) and shoulder line
    (right to left) from the pose model's 3D landmarks world (N, 17, 3), unit length; NaN where
    unknown."""
    w = np.asarray(world, dtype=float)
    axes = np.stack([0.5 * (w[:, 11] + w[:, 12]) - 0.5 * (w[:, 5] + w[:, 6]), w[:, 5] - w[:, 6]], 1)
    norm = np.linalg.norm(axes, axis=-1, keepdims=True)
    return np.where(norm > 1e-6, axes / np.where(norm > 1e-6, norm, 1.0), np.nan)


def trunk_frames(axes: np.ndarray) -> np.ndarray:
    """Camera <- person rotation (N, 3, 3) per person from their trunk axes (`trunk_axes`, camera
    axes): the person's down (+y) is the trunk's down, their left (+x, the image's right when
    they face the camera) the shoulder line made orthogonal to it, and z = x cross y points away
    from where they face. So a camera that looks down at the person, or a person turned aside or
    with their back to it, keeps the arm model, its priors and its angles in the person's own
    axes. Identity where the trunk is unknown, the shoulder line is mostly along the trunk, or the
    trunk does not point down at all (MAX_TILT_DEG: level, or hips above shoulders, a glitch for
    people standing or sitting). A trunk leaning far but downwards is still the person's frame:
    on the shared recording one person bends 45-64 degrees sideways in one camera, and there the
    camera's axes (someone upright, facing it) put a raised arm across the midline, where the
    shoulder limits refuse the 2D (elevation errors of 30-50 degrees under the old 60-degree cut)."""
    out = np.empty((len(axes), 3, 3))
    _frames(np.ascontiguousarray(axes, dtype=np.float64), np.cos(np.radians(MAX_TILT_DEG)), out)
    return out


@numba.njit(cache=True)
def _frames(axes, min_down, out):  # trunk_frames' arithmetic: numpy's per-call overhead is the cost here
    for i in range(axes.shape[0]):
        d0, d1, d2 = axes[i, 0, 0], axes[i, 0, 1], axes[i, 0, 2]
        n = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        a0, a1, a2 = axes[i, 1, 0], axes[i, 1, 1], axes[i, 1, 2]
        ok = n > 0 and np.isfinite(n) and np.isfinite(a0 + a1 + a2)
        if ok:
            y0, y1, y2 = d0 / n, d1 / n, d2 / n
            dot = a0 * y0 + a1 * y1 + a2 * y2
            x0, x1, x2 = a0 - dot * y0, a1 - dot * y1, a2 - dot * y2
            width = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
            ok = width > 0.5 and y1 > min_down
        if not ok:
            out[i] = np.eye(3)
            continue
        x0, x1, x2 = x0 / width, x1 / width, x2 / width
        z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
        out[i, 0, 0], out[i, 1, 0], out[i, 2, 0] = x0, x1, x2  # columns: the person's axes
        out[i, 0, 1], out[i, 1, 1], out[i, 2, 1] = y0, y1, y2
        out[i, 0, 2], out[i, 1, 2], out[i, 2, 2] = z0, z1, z2


def world_targets(
    world: np.ndarray, lengths: np.ndarray, frames: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and wrist about the shoulder per lane (2N, 2, 3), in the lanes' length units, from
    the pose model's 3D landmarks world (N, 17, 3): the model's segment directions, our limb
    lengths (its metres and our pixels never need to agree), turned into each lane's person axes
    (frames (2N, 3, 3), camera <- person) when given; and world_ok (2N, 2), 1 where the upper arm
    / forearm gives a depth target: both its joints known and the model's segment pointing at
    least DECISIVE_DEPTH of its length towards or away from the camera. Nearer the image plane
    the model's depth direction is little better than a coin on real people (measured on the
    shared four-camera recording, segments truly >= 0.3 of their length along the axis: 65 % right
    where the model says < 0.3, 73 % at 0.3-0.5, 89-91 % above 0.5), and there one camera's 2D
    and the other priors decide better without it. (0.5 did better still on that recording but
    lost the synthetic tests' far more accurate landmarks: test_trunk_frame.)"""
    arms = np.asarray(world, dtype=float)[:, ARM_INDEX].reshape(-1, 3, 3)  # (2N, joint, xyz)
    upper, fore = arms[:, 1] - arms[:, 0], arms[:, 2] - arms[:, 1]
    nu = np.linalg.norm(upper, axis=-1, keepdims=True)
    nf = np.linalg.norm(fore, axis=-1, keepdims=True)
    known = np.isfinite(arms).all((-1, -2)) & (nu[:, 0] > 1e-6) & (nf[:, 0] > 1e-6)
    with np.errstate(invalid="ignore", divide="ignore"):
        elbow = upper / nu * lengths[:, :1]
        wrist = elbow + fore / nf * lengths[:, 1:]
        decisive = np.stack([np.abs(upper[:, 2]) >= DECISIVE_DEPTH * nu[:, 0],
                             np.abs(fore[:, 2]) >= DECISIVE_DEPTH * nf[:, 0]], -1)  # fmt: skip
    targets = np.stack([elbow, wrist], 1)
    if frames is not None:  # into each lane's person axes
        targets = targets @ frames
    targets = np.where(known[:, None, None], targets, 0.0)
    return targets, (known[:, None] & decisive).astype(float)
