"""`estimate_multiview`: two or more cameras of one stream in, per-frame per-person records out.

    for item in estimate_multiview(read_stream("session.jsonl")):
        if isinstance(item, MultiviewIssue): report(item.code, item.message)
        else: use(item.t, item.person, item.views, item.keypoints, item.points3d, item.angles)

Stages: tracks per camera -> bad-input checks (frozen camera, keypoints outside the declared
image) -> clock offset and resampling of camera 2 onto camera 1's timestamps -> geometry (a
calibration, or ESSAC self-calibration on up to `calibration_frames` frames spread over the
stream; then a bone-length check of the reconstruction) -> swapped-id repair -> person
association -> correction (eqs. 4.7-4.10) -> triangulation and limb-length scale -> arm angles
by the SSGA against both views. A frame without camera 2 (dropped, frozen, not calibrated) is
fitted to camera 1 alone from the same optimiser state, and two-view resumes when camera 2
returns. The first two cameras with frames are used; more are reported and ignored. Issues are
yielded as found (like `iter_stream`), each with a stable code and what Taiso fell back to.
The whole stream is processed at once (offline `taiso estimate`); the correction is causal.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from server.estimation.keypoints import ARM_JOINTS, NUM_JOINTS
from server.estimation.optimisers import SSGA, SSGAConfig
from server.protocol.stream import Stream

from . import checks
from .correction import correct
from .correspondences import (
    CameraTrack,
    associate,
    camera_tracks,
    estimate_offset,
    gather,
    order_by_position,
    resample,
)
from .essac import EssacResult, essac
from .focal import skew
from .fundamental import DegenerateCorrespondences
from .rig import Camera
from .triangulation import bone_lengths
from .two_view import ARM_BONES, TwoViewGeometry, arm_observation, limb_scale

DEFAULT_LIMBS = (0.30, 0.30, 0.25, 0.25)  # m: l1 left/right, l2 left/right (SPEC §7 body)
CALIBRATED_TAU = 3.0  # px, τ with a calibration file (no noise estimate from ESSAC)
MIN_FRAMES = 20  # frames seen by both cameras before self-calibration is tried
MAX_BONE_SPREAD = 0.15  # median relative bone-length deviation beyond which 3D is not trusted


@dataclass
class MultiviewConfig:
    calibration_frames: int = 120  # most frames ESSAC sees, spread over the stream (see docs)
    tau: float | None = None  # px; default: INLIER_SIGMAS x the noise ESSAC measured
    max_offset: float = 0.25  # s, largest clock offset searched (see estimate_offset)
    offset: float | None = None  # s, a known clock offset (skips the estimate)
    limb_lengths: tuple[float, float, float, float] = DEFAULT_LIMBS  # scale of self-calibration
    use_declared_focals: bool = True  # phones that report fx keep it; else ESSAC estimates it
    ssga: SSGAConfig | None = field(default_factory=lambda: SSGAConfig(agents=100, iterations=300))
    seed: int = 0


@dataclass(frozen=True)
class MultiviewIssue:
    code: str
    message: str
    t: float | None = None


@dataclass
class MultiviewRecord:
    t: float  # camera 1's clock
    frame: int  # camera 1's frame number
    person: int  # camera 1's person slot
    views: tuple[str, ...]  # cameras this record used
    keypoints: np.ndarray  # (2, 17, 2) corrected pixels in camera 1 and 2 (NaN = unknown)
    replaced: np.ndarray  # (2, 17) which points the correction replaced
    points3d: np.ndarray | None = None  # (17, 3) camera 1's frame, metres; None in one view
    angles: np.ndarray | None = None  # (2, 4) SPEC §2 order; None without an optimiser


@dataclass
class _Geometry:
    F: np.ndarray | None = None
    tau: float = CALIBRATED_TAU
    rig: TwoViewGeometry | None = None
    offset: float = 0.0


def estimate_multiview(
    stream: Stream,
    config: MultiviewConfig | None = None,
    calibration: dict[str, Camera] | None = None,
) -> Iterator[MultiviewRecord | MultiviewIssue]:
    """Records and issues for a stream; see the module docstring. `calibration` maps camera
    ids to calibrated cameras (`importers.calibration_toml`) and replaces self-calibration."""
    cfg = config or MultiviewConfig()
    tracks = camera_tracks(stream)
    ids = list(tracks)
    if len(ids) < 2:
        yield MultiviewIssue("one_camera", f"only {len(ids)} camera sent frames: use the monocular estimator")
        return
    if len(ids) > 2:
        yield MultiviewIssue("extra_cameras_ignored", f"using {ids[0]} and {ids[1]}; ignoring {', '.join(ids[2:])}")
    a, b = tracks[ids[0]], tracks[ids[1]]
    info = {c.id: c for c in stream.header.cameras}
    centre_known = True
    for track in (a, b):
        for issue in _check_track(track, info[track.camera].width, info[track.camera].height):
            centre_known &= issue.code != "resolution_mismatch"
            yield issue
    offsets: list[float] = [0.0]
    if cfg.offset is not None:
        offsets = [cfg.offset]
    else:
        offset, corr = estimate_offset(a, b, cfg.max_offset)
        if corr < 0.5:
            yield MultiviewIssue(
                "clock_offset_unreliable",
                f"arm motion correlates only {corr:.2f} across the cameras: trusting the timestamps",
            )
        else:
            offsets = [offset, 0.0]
    geometry = _Geometry(offset=offsets[0])
    if calibration is not None:
        try:
            rig = TwoViewGeometry.from_cameras(calibration[a.camera], calibration[b.camera])
            geometry = _Geometry(_fundamental(rig), cfg.tau or CALIBRATED_TAU, rig, offsets[0])
        except (KeyError, AttributeError) as exc:
            yield MultiviewIssue(
                "calibration_mismatch",
                f"the calibration has no usable camera {exc}: self-calibrating instead",
            )
    if geometry.F is None:
        declared = [info[i].intrinsics for i in ids[:2]]
        focals = None
        if cfg.use_declared_focals and all(k is not None for k in declared):
            focals = (declared[0].fx, declared[1].fx)
        sizes = [(info[i].width, info[i].height) for i in ids[:2]]
        geometry = yield from _self_calibrate(cfg, a, b, offsets, sizes, centre_known, focals)
    if len(offsets) > 1 or cfg.offset is not None:
        yield MultiviewIssue(
            "clock_offset",
            f"camera {b.camera}'s clock is taken as {geometry.offset * 1000:+.0f} ms from camera {a.camera}'s",
        )
    yield from _track(cfg, a, b, geometry, tuple(ids[:2]))


def _check_track(track: CameraTrack, width: int, height: int) -> Iterator[MultiviewIssue]:
    """Issues of one camera; frozen frames are blanked in place (they become missing)."""
    share = checks.outside_share(track, width, height)
    if share > checks.OUTSIDE_SHARE:
        yield MultiviewIssue(
            "resolution_mismatch",
            f"{share:.0%} of camera {track.camera}'s "
            f"keypoints lie outside its declared {width}x{height} image: its "
            "principal point is unknown; correction only, no 3D",
        )
    frozen = checks.frozen_frames(track)
    for start, stop in checks.runs(frozen):
        yield MultiviewIssue(
            "camera_frozen",
            f"camera {track.camera} repeated identical keypoints for {stop - start} frames: one view there",
            float(track.times[start]),
        )
    track.keypoints[frozen] = np.nan


def _ordered(people: np.ndarray) -> np.ndarray:
    return np.take_along_axis(people, order_by_position(people)[..., None, None], axis=1)


def _fundamental(g: TwoViewGeometry) -> np.ndarray:
    F = np.linalg.inv(g.K2).T @ skew(g.t) @ g.R @ np.linalg.inv(g.K1)
    return F / np.linalg.norm(F)


def _self_calibrate(cfg, a: CameraTrack, b: CameraTrack, offsets: list[float], sizes,
                    centre_known: bool, focals):  # fmt: skip
    """ESSAC on up to `calibration_frames` frames spread over everything both cameras saw, for
    each candidate clock offset (the one with the smaller epipolar noise wins)."""
    pp = [np.array(s) / 2.0 for s in sizes] if centre_known else [None, None]
    period = float(np.median(np.diff(b.times))) if len(b.times) > 1 else 1.0
    p1 = _ordered(a.keypoints)
    fits: list[tuple[EssacResult, float, np.ndarray]] = []
    problem = "no frame is seen by both cameras"
    for off in offsets:
        p2 = _ordered(resample(b, a.times + off, 1.5 * period))
        people = min(p1.shape[1], p2.shape[1])
        seen = np.flatnonzero(np.isfinite(p1).any(axis=(1, 2, 3)) & np.isfinite(p2).any(axis=(1, 2, 3)))
        if len(seen) < MIN_FRAMES:
            problem = f"only {len(seen)} frames seen by both cameras (need {MIN_FRAMES})"
            continue
        rows = seen[np.linspace(0, len(seen) - 1, min(len(seen), cfg.calibration_frames)).astype(int)]
        q1, q2, bones = _pairs(p1[rows, :people], p2[rows, :people])
        try:
            fits.append((essac(q1, q2, pp[0], pp[1], bones, rng=np.random.default_rng(cfg.seed),
                               known_focals=focals), off, rows))  # fmt: skip
        except DegenerateCorrespondences as exc:
            problem = str(exc)
    if not fits:
        yield MultiviewIssue("degenerate_motion", f"{problem}; one view only")
        yield MultiviewIssue("not_calibrated", "the cameras could not be calibrated: every frame "
                             "uses camera 1 alone")  # fmt: skip
        return _Geometry(offset=offsets[0])
    result, off, rows = min(fits, key=lambda fit: fit[0].sigma)
    tau = cfg.tau if cfg.tau is not None else result.threshold
    focal = (
        f", f1 = {result.f1:.0f} px, f2 = {result.f2:.0f} px (essential cost of the consensus "
        f"{result.essential_cost:.3f})"
        if result.f1
        else ""
    )
    yield MultiviewIssue("self_calibrated", f"ESSAC on {len(rows)} frames: noise "
                         f"{result.sigma:.2f} px, τ = {tau:.2f} px{focal}",
                         float(a.times[rows[-1]]))  # fmt: skip
    rig = TwoViewGeometry.from_essac(result, *sizes) if result.f1 is not None else None
    return _Geometry(result.F, tau, rig, off)


def _pairs(p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, P, 17, 2) -> (T, P*17, 2) tracks and the arm bones of every person slot."""
    t, p = p1.shape[:2]
    bones = (ARM_BONES[None] + NUM_JOINTS * np.arange(p)[:, None, None]).reshape(-1, 2)
    return p1.reshape(t, p * NUM_JOINTS, 2), p2.reshape(t, p * NUM_JOINTS, 2), bones


def _padded(x: np.ndarray, people: int) -> np.ndarray:
    out = np.full((x.shape[0], people) + x.shape[2:], np.nan)
    n = min(people, x.shape[1])
    out[:, :n] = x[:, :n]
    return out


def _track(cfg, a: CameraTrack, b: CameraTrack, g: _Geometry, ids: tuple[str, str]):
    p1 = a.keypoints
    t_count, people = p1.shape[:2]
    period = float(np.median(np.diff(b.times))) if len(b.times) > 1 else 1.0
    p2_raw = _padded(resample(b, a.times + g.offset, 1.5 * period), max(people, b.people))
    p2 = np.full_like(p1, np.nan)
    if g.F is None:
        q1, q2 = p1, p2
        r1 = r2 = np.zeros(p1.shape[:-1], bool)
    else:
        swapped = checks.swapped_frames(g.F, p1, p2_raw[:, :people], g.tau)
        for start, stop in checks.runs(swapped):
            yield MultiviewIssue(
                "cameras_swapped",
                f"frames {start}-{stop - 1} fit the cameras with their ids exchanged: swapped back",
                float(a.times[start]),
            )
        if swapped.any():
            p1, p2_raw = p1.copy(), p2_raw.copy()
            p1[swapped], p2_raw[swapped, :people] = p2_raw[swapped, :people], p1[swapped].copy()
        p2 = gather(p2_raw, associate(g.F, p1, p2_raw, gate=4.0 * g.tau))
        fixed = correct(g.F, p1, p2, g.tau)
        q1, q2, r1, r2 = fixed.p1, fixed.p2, fixed.replaced1, fixed.replaced2
        spread = _bone_spread(g.rig, q1, q2) if g.rig is not None else 0.0
        if not spread <= MAX_BONE_SPREAD:
            yield MultiviewIssue(
                "geometry_unreliable",
                f"limb lengths of the two-view reconstruction "
                f"vary by {spread:.0%} (more than {MAX_BONE_SPREAD:.0%}): the "
                "self-calibration is wrong; one view only, uncorrected",
            )
            g = _Geometry(offset=g.offset)
            q1, q2, p2 = a.keypoints, np.full_like(p1, np.nan), np.full_like(p1, np.nan)
            r1 = r2 = np.zeros(p1.shape[:-1], bool)
    # Two views where camera 2 really saw the person: predictions fill joints, not dropouts.
    two_view = np.isfinite(q1).all(-1).any(-1) & np.isfinite(p2).all(-1).any(-1)  # (T, P)
    points, angles, rig = None, None, g.rig
    if rig is not None:
        points = rig.triangulate(q1, q2)
        if not rig.metric:
            try:
                # Every two-view frame votes (medians): the scale of the whole session.
                seen = np.where(two_view[..., None, None], points, np.nan)
                rig = rig.scaled(limb_scale(seen, np.array(cfg.limb_lengths)))
                points = rig.triangulate(q1, q2)
            except ValueError as exc:
                yield MultiviewIssue("no_scale", f"{exc}; 3D stays in baseline units")
        if cfg.ssga is not None:
            angles = _arm_angles(cfg, rig, q1, q2, points, two_view)
    for k in range(t_count):
        for p in range(people):
            if not np.isfinite(q1[k, p]).any():
                continue
            both = bool(two_view[k, p] and g.F is not None)
            yield MultiviewRecord(
                t=float(a.times[k]),
                frame=int(a.frames[k]),
                person=p,
                views=ids if both else (ids[0],),
                keypoints=np.stack([q1[k, p], q2[k, p]]),
                replaced=np.stack([r1[k, p], r2[k, p]]),
                points3d=points[k, p] if (points is not None and both) else None,
                angles=None if angles is None else angles[k, p],
            )


def _bone_spread(rig: TwoViewGeometry, p1: np.ndarray, p2: np.ndarray) -> float:
    """Median relative deviation of the arm bones' triangulated lengths from their medians:
    a few per cent for a right geometry, tens of per cent for a wrong one."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lengths = bone_lengths(rig.triangulate(p1, p2), ARM_BONES)
        rel = np.abs(lengths / np.nanmedian(lengths, axis=0) - 1.0)
        return float(np.nanmedian(rel))


def _arm_angles(cfg, rig: TwoViewGeometry, q1, q2, points, two_view) -> np.ndarray:
    """(T, P, 2, 4) SSGA angles against both views; a frame without view 2 weighs it zero (a
    one-view perspective fit about the last triangulated shoulders)."""
    t_count, people = q1.shape[:2]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lengths = np.nanmedian(bone_lengths(points, ARM_BONES), axis=0)  # (P, 4)
    lengths = np.where(np.isfinite(lengths), lengths, np.array(cfg.limb_lengths))
    lengths = lengths.reshape(people, 2, 2).transpose(0, 2, 1)  # (P, side, [l1, l2])
    optimiser = SSGA(cfg.ssga, seed=cfg.seed)
    shoulders = np.full((people, 2, 3), np.nan)
    out = np.full((t_count, people, 2, 4), np.nan)
    for k in range(t_count):
        seen = points[k][:, ARM_JOINTS[:, 0]]  # (P, 2, 3)
        fresh = np.isfinite(seen) & two_view[k][:, None, None]
        shoulders = np.where(fresh, seen, shoulders)
        v2 = np.where(two_view[k][:, None, None], q2[k], np.nan)
        obs = arm_observation(rig, q1[k], v2, np.nan_to_num(shoulders), lengths)
        known = np.isfinite(shoulders).all(-1)  # (P, 2)
        active = known.reshape(-1) & (obs.weight.sum((1, 2)) > 0)
        best = optimiser.solve(obs, None, active)
        out[k] = np.where(active.reshape(people, 2)[..., None], best.reshape(people, 2, 4), np.nan)
    return out
