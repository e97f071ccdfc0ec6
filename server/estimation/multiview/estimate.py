"""`estimate_multiview`: two or more cameras of one stream in, per-frame per-person records out.

    for item in estimate_multiview(read_stream("session.jsonl")):
        if isinstance(item, MultiviewIssue): report(item.code, item.message)
        else: use(item.t, item.person, item.views, item.keypoints, item.points3d, item.angles)

The first camera with frames is the reference: its clock, frame numbers, person slots and axes
are the output's. Stages: tracks per camera -> bad-input checks (frozen camera, keypoints
outside the declared image) -> for every other camera against the reference: clock offset and
resampling onto the reference's timestamps, geometry (a calibration, or ESSAC self-calibration
on the subject's joints alone in up to `calibration_frames` frames spread over the stream, focal
lengths outside the plausible range rejected; the reference's focal length, once one pair has
estimated it, is held for the next pairs), swapped-id repair, person association, a bone-length
check and the scale of the pair from the subject's limbs (`MultiviewConfig.body`) -> correction of every view against
all the others (eqs. 4.7-4.10, majority vote with three or more views) -> the self-calibrated
cameras refined together on the corrected points (reprojection into every view and limb
rigidity; with them the focal lengths ESSAC estimated, judged plausible again), then the
correction again with the refined geometry -> points that jump off their joint's track
(outliers along their epipolar lines) replaced by the track's local fit -> triangulation over
every view that saw the person -> arm angles by the SSGA against all those views. A camera that
drops out for some frames (dropped, frozen) weighs nothing there and counts again when it
returns; a camera that never calibrates is reported and left out. Each camera's status is
reported once (`camera_status`). Issues are yielded as each stage ends (like `iter_stream`), each with a
stable code and what Taiso fell back to. The whole stream is processed at once (offline
`taiso estimate`); the correction is causal, the track check looks 3 frames ahead.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from server.estimation.body_measures import UPPER_ARM_PER_HEIGHT, BodyMeasures
from server.estimation.keypoints import ARM_JOINTS, NUM_JOINTS
from server.estimation.optimisers import SSGA, SSGAConfig
from server.protocol.stream import Stream

from . import checks
from .correction import correct, correct_views
from .correspondences import (
    CameraTrack,
    associate,
    camera_tracks,
    estimate_offset,
    gather,
    resample,
)
from .essac import INLIER_SIGMAS, MIN_THRESHOLD, EssacResult, essac, limb_jumps, robust_sigma, track_jumps
from .focal import PLAUSIBLE_FOCAL, FocalPrior, is_plausible, plausible_focals, skew
from .fundamental import DegenerateCorrespondences, sampson_distance
from .rig import Camera
from .subject import choose_subject, ranked
from .triangulation import bone_lengths
from .two_view import ARM_BONES, TwoViewGeometry, limb_scale
from .views import ViewSet, arm_observation, refine, reprojection_errors

CALIBRATED_TAU = 3.0  # px, τ of a calibrated pair whose noise cannot be measured (no common frames)
MIN_FRAMES = 20  # frames seen by both cameras before self-calibration is tried
MAX_BONE_SPREAD = 0.15  # median relative bone-length deviation beyond which 3D is not trusted
REFINE_FRAMES = 60  # frames, spread over the stream, of the joint refinement of the cameras
# ... when it frees focal lengths too: the two views' perspective tells them apart only weakly,
# so more frames (bench/multiview.py selfcal: 150 halved the worst runs' focal errors against 60).
FOCAL_REFINE_FRAMES = 150
MAX_CANDIDATES = 3  # people of another camera tried as the subject's match there, largest first
# Epipolar noise of a calibrated pair, as a share of the image side, beyond which the calibration
# is not this stream's (measured: a detector's ~0.5 %; a camera turned 5° from its file ~3 %).
MAX_CALIBRATED_NOISE = 0.02


@dataclass
class MultiviewConfig:
    calibration_frames: int = 120  # most frames ESSAC sees, spread over the stream (see docs)
    tau: float | None = None  # px; default: INLIER_SIGMAS x the noise ESSAC measured
    max_offset: float = 0.25  # s, largest clock offset searched (see estimate_offset)
    offset: float | None = None  # s, a known clock offset of every camera (skips the estimate)
    # The subject's measures, the metric scale of self-calibration; None: the population's
    # proportions (BodyMeasures.proportions()).
    body: BodyMeasures | None = None
    person: int | None = None  # the subject's person slot in the reference camera; None: automatic
    use_declared_focals: bool = True  # phones that report fx keep it; else ESSAC estimates it
    # A weak prior on the focal lengths ESSAC and the joint refinement estimate (never on declared
    # ones): phones' video, f ≈ 0.68 × the image diagonal (docs/multiview.md); None: the images alone.
    focal_prior: FocalPrior | None = field(default_factory=FocalPrior)
    ssga: SSGAConfig | None = field(default_factory=lambda: SSGAConfig(agents=100, iterations=300))
    seed: int = 0


@dataclass(frozen=True)
class MultiviewIssue:
    code: str
    message: str
    t: float | None = None
    camera: str | None = None  # the camera it concerns, when one does
    status: str | None = None  # camera_status only: "3d", "correction" or "left_out"


@dataclass
class MultiviewRecord:
    t: float  # the reference camera's clock
    frame: int  # the reference camera's frame number
    person: int  # the reference camera's person slot
    views: tuple[str, ...]  # cameras this record used, the reference first
    keypoints: np.ndarray  # (len(views), 17, 2) corrected pixels per used camera (NaN = unknown)
    replaced: np.ndarray  # (len(views), 17) which points the correction replaced
    points3d: np.ndarray | None = None  # (17, 3) reference frame, metres; None under two views
    angles: np.ndarray | None = None  # (2, 4) SPEC §2 order; None without an optimiser


@dataclass
class _Pair:
    """One camera against the reference: its clock offset and what calibrated it."""

    track: CameraTrack
    offset: float = 0.0
    F: np.ndarray | None = None  # x_camᵀ F x_ref = 0; None: not calibrated
    tau: float = CALIBRATED_TAU
    rig: TwoViewGeometry | None = None
    how: str = ""  # how it was calibrated, for its camera_status
    estimated: tuple[bool, bool] = (False, False)  # which focal lengths (reference, camera) ESSAC estimated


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
    info = {c.id: c for c in stream.header.cameras}
    centre_known = {}
    for track in tracks.values():
        centre_known[track.camera] = True
        for issue in _check_track(track, info[track.camera].width, info[track.camera].height):
            centre_known[track.camera] &= issue.code != "resolution_mismatch"
            yield issue
    ref = tracks[ids[0]]
    subject = yield from _subject(cfg, ref, calibration is None or any(c not in calibration for c in ids))
    pairs: list[_Pair] = []
    ref_focal = None  # the reference's focal length once a pair has estimated it
    for cam in ids[1:]:
        pair = yield from _calibrate_pair(cfg, ref, tracks[cam], info, centre_known, calibration, ref_focal,
                                          subject)  # fmt: skip
        if pair.rig is not None and ref_focal is None:
            ref_focal = float(pair.rig.K1[0, 0])
        pairs.append(pair)
    filed = [pair for pair in pairs if pair.how.startswith("calibration file")]
    if cfg.tau is None and len(filed) > 1:
        # One detector, one noise: a pair whose σ̂ is inflated (a camera seeing the person from
        # behind mislabels left and right) must not widen its own gate.
        tau = float(np.median([pair.tau for pair in filed]))
        for pair in filed:
            pair.tau, pair.how = tau, f"calibration file, τ = {tau:.2f} px (median of the calibrated pairs)"
    yield from _track(cfg, ref, pairs, subject)


def _subject(cfg, ref: CameraTrack, self_calibrating: bool):
    """The reference camera's person slot whose keypoints alone calibrate (`subject.py`)."""
    try:
        subject, why = choose_subject(ref.keypoints, cfg.person)
    except ValueError as exc:
        subject, why = choose_subject(ref.keypoints)
        yield MultiviewIssue("person_not_found", f"{exc}: the subject is person {subject} ({why}) instead",
                             camera=ref.camera)  # fmt: skip
    if self_calibrating and (ref.people > 1 or cfg.person is not None):
        yield MultiviewIssue("subject", f"person {subject} of camera {ref.camera} ({why}) is the subject: only "
                             "their keypoints calibrate the cameras and set the scale", camera=ref.camera)  # fmt: skip
    return subject


def _body(cfg) -> BodyMeasures:
    return cfg.body or BodyMeasures.proportions()


def _limbs(cfg) -> np.ndarray:
    """(4,) the subject's arm bones in `ARM_BONES` order: upper arms, then forearms (m)."""
    body = _body(cfg)
    return np.array([body.upper_arm, body.upper_arm, body.forearm, body.forearm])


def _scale_source(cfg) -> str:
    body = _body(cfg)
    limbs = f"upper arm {body.upper_arm:.3f} m, forearm {body.forearm:.3f} m"
    if body.source == "measured":
        return f"the person's measured limbs ({limbs})"
    height = body.upper_arm / UPPER_ARM_PER_HEIGHT
    if body.source == "height":
        return f"the person's height, {height:.2f} m, by body proportions ({limbs})"
    return (
        f"body-proportion priors of a {height:.2f} m adult ({limbs}), not this person's measures: "
        "give their height (--height) for a closer scale"
    )


def _check_track(track: CameraTrack, width: int, height: int) -> Iterator[MultiviewIssue]:
    """Issues of one camera; frozen frames are blanked in place (they become missing)."""
    share = checks.outside_share(track, width, height)
    if share > checks.OUTSIDE_SHARE:
        yield MultiviewIssue(
            "resolution_mismatch",
            f"{share:.0%} of camera {track.camera}'s "
            f"keypoints lie outside its declared {width}x{height} image: its "
            "principal point is unknown; correction only, no 3D",
            camera=track.camera,
        )
    frozen = checks.frozen_frames(track)
    for start, stop in checks.runs(frozen):
        yield MultiviewIssue(
            "camera_frozen",
            f"camera {track.camera} repeated identical keypoints for {stop - start} frames: it is left out there",
            float(track.times[start]),
            camera=track.camera,
        )
    track.keypoints[frozen] = np.nan


def _calibrate_pair(cfg, a: CameraTrack, b: CameraTrack, info, centre_known, calibration, ref_focal,
                    subject: int):  # fmt: skip
    """Clock offset and geometry of camera b against the reference camera a."""
    offsets: list[float] = [0.0]
    if cfg.offset is not None:
        offsets = [cfg.offset]
    else:
        offset, corr = estimate_offset(a, b, cfg.max_offset)
        if corr < 0.5:
            yield MultiviewIssue(
                "clock_offset_unreliable",
                f"arm motion correlates only {corr:.2f} across cameras {a.camera} and {b.camera}: "
                "trusting the timestamps",
                camera=b.camera,
            )
        else:
            offsets = [offset, 0.0]
    pair = _Pair(b, offsets[0])
    if calibration is not None:
        try:
            rig = TwoViewGeometry.from_cameras(calibration[a.camera], calibration[b.camera])
            F = _fundamental(rig)
            # The clock offset whose pairs fit the calibrated geometry better wins.
            sigma, off = min((_measured_sigma(F, a, b, off), off) for off in offsets)
            tau = cfg.tau or (max(INLIER_SIGMAS * sigma, MIN_THRESHOLD) if np.isfinite(sigma) else CALIBRATED_TAU)
            pair = _Pair(b, off, F, tau, rig, f"calibration file, τ = {tau:.2f} px")
            side = max(info[b.camera].width, info[b.camera].height)
            if np.isfinite(sigma) and sigma > MAX_CALIBRATED_NOISE * side:
                yield MultiviewIssue(
                    "geometry_unreliable",
                    f"camera {b.camera}'s keypoints miss the epipolar lines of the calibration by "
                    f"{sigma:.0f} px (more than {MAX_CALIBRATED_NOISE:.0%} of its image): the calibration "
                    f"is wrong for this stream; camera {b.camera} is left out",
                    camera=b.camera,
                )
                return _Pair(b, off, how="its calibration does not fit its keypoints")
        except (KeyError, AttributeError) as exc:
            yield MultiviewIssue(
                "calibration_mismatch",
                f"the calibration has no usable camera {exc}: self-calibrating camera {b.camera} instead",
                camera=b.camera,
            )
    if pair.F is None:
        declared = [info[c].intrinsics for c in (a.camera, b.camera)]
        focals = None
        if cfg.use_declared_focals and all(k is not None for k in declared):
            focals = (declared[0].fx, declared[1].fx)
        elif ref_focal is not None:
            focals = (ref_focal, declared[1].fx if cfg.use_declared_focals and declared[1] else None)
        sizes = [(info[c].width, info[c].height) for c in (a.camera, b.camera)]
        known = centre_known[a.camera] and centre_known[b.camera]
        pair = yield from _self_calibrate(cfg, a, b, offsets, sizes, known, focals, subject)
    if len(offsets) > 1 or cfg.offset is not None:
        yield MultiviewIssue(
            "clock_offset",
            f"camera {b.camera}'s clock is taken as {pair.offset * 1000:+.0f} ms from camera {a.camera}'s",
            camera=b.camera,
        )
    return pair


def _measured_sigma(F: np.ndarray, a: CameraTrack, b: CameraTrack, offset: float) -> float:
    """σ̂ of a calibrated pair (px) from the Sampson distances of its people matched by F,
    twice re-estimated on those below the gate (confident outliers must not inflate it); inf
    when the cameras share no frame."""
    p2 = resample(b, a.times + offset, 1.5 * _period(b))
    p2 = gather(p2, associate(F, a.keypoints, p2, gate=np.inf))
    d = sampson_distance(F, a.keypoints.reshape(-1, 2), p2.reshape(-1, 2))
    d = d[np.isfinite(d)]
    # Start from the lower quartile (0.3186 σ for |N(0, σ)|): a camera that sees the person from
    # behind mislabels a third of the joints, which would inflate a median.
    sigma = float(np.quantile(d, 0.25) / 0.3186) if len(d) else np.nan
    for _ in range(2):
        if not np.isfinite(sigma):
            break
        sigma = robust_sigma(d[d < INLIER_SIGMAS * sigma])
    return sigma if np.isfinite(sigma) else np.inf


def _fundamental(g: TwoViewGeometry) -> np.ndarray:
    F = np.linalg.inv(g.K2).T @ skew(g.t) @ g.R @ np.linalg.inv(g.K1)
    return F / np.linalg.norm(F)


def _period(track: CameraTrack) -> float:
    return float(np.median(np.diff(track.times))) if len(track.times) > 1 else 1.0


def _self_calibrate(cfg, a: CameraTrack, b: CameraTrack, offsets: list[float], sizes,
                    centre_known: bool, focals, subject: int):  # fmt: skip
    """ESSAC on the subject's joints in up to `calibration_frames` frames spread over everything
    both cameras saw. The subject's match in camera b is whichever of its largest people fits an
    epipolar geometry best; then each candidate clock offset is tried (the smaller noise wins).
    Focal lengths outside the plausible range are rejected (`_plausible`)."""
    pp = [np.array(s) / 2.0 for s in sizes] if centre_known else [None, None]
    p1 = a.keypoints[:, subject]  # (T, 17, 2)

    def attempt(off: float, slot: int, known=focals, tied: bool = False):
        p2 = resample(b, a.times + off, 1.5 * _period(b))[:, slot]
        seen = np.flatnonzero(np.isfinite(p1).any(axis=(1, 2)) & np.isfinite(p2).any(axis=(1, 2)))
        if len(seen) < MIN_FRAMES:
            raise DegenerateCorrespondences(f"only {len(seen)} frames seen by both cameras (need {MIN_FRAMES})")
        rows = seen[np.linspace(0, len(seen) - 1, min(len(seen), cfg.calibration_frames)).astype(int)]
        q1, q2, bones = _pairs(p1[rows, None], p2[rows, None])
        result = essac(q1, q2, pp[0], pp[1], bones, rng=np.random.default_rng(cfg.seed), known_focals=known,
                       tied_focals=tied, focal_prior=cfg.focal_prior)  # fmt: skip
        return result, off, slot, rows, float(np.nanmedian(sampson_distance(result.F, q1, q2))), (q1, q2)

    problem = "no frame is seen by both cameras"
    subject_frames = np.flatnonzero(np.isfinite(p1).any(axis=(1, 2)))
    candidates = ranked(resample(b, a.times + offsets[0], 1.5 * _period(b)), subject_frames, MAX_CANDIDATES)
    fits = []
    for slot in candidates:  # the subject's match: all its joints fit one geometry, another body's do not
        try:
            fits.append(attempt(offsets[0], slot))
        except DegenerateCorrespondences as exc:
            problem = str(exc)
    if fits:
        slot = min(fits, key=lambda fit: fit[4])[2]
        fits = [fit for fit in fits if fit[2] == slot]
        for off in offsets[1:]:
            try:
                fits.append(attempt(off, slot))
            except DegenerateCorrespondences as exc:
                problem = str(exc)
    if not fits:
        yield MultiviewIssue("degenerate_motion", f"cameras {a.camera} and {b.camera}: {problem}", camera=b.camera)
        yield MultiviewIssue("not_calibrated", f"camera {b.camera} could not be calibrated against camera "
                             f"{a.camera}: it is left out", camera=b.camera)  # fmt: skip
        return _Pair(b, offsets[0])
    result, off, slot, rows, _, subject_tracks = min(fits, key=lambda fit: fit[0].sigma)
    typical = _typical_focals(cfg, sizes, focals)
    if result.f1 is not None:
        result = yield from _plausible(result, lambda **kw: attempt(off, slot, **kw)[0], a, b, sizes, focals,
                                       typical is not None)  # fmt: skip
        if typical is not None:
            result, typical = yield from _typical_fallback(result, lambda: attempt(off, slot, known=typical)[0],
                                                           a, b, sizes, subject_tracks, typical)  # fmt: skip
    tau = cfg.tau if cfg.tau is not None else result.threshold
    prior = _prior_note(cfg, focals)
    source = "held at a typical phone's focal length, not estimated" if typical else _focal_source(focals, prior)
    focal = (
        f", f1 = {result.f1:.0f} px, f2 = {result.f2:.0f} px ({source}; essential cost of "
        f"the consensus {result.essential_cost:.3f})"
        if result.f1
        else ""
    )
    planar = "; near-planar motion, pose from the body-plane homography" if result.near_planar else ""
    how = f"ESSAC on {len(rows)} frames: noise {result.sigma:.2f} px, τ = {tau:.2f} px{focal}{planar}"
    yield MultiviewIssue("self_calibrated", f"cameras {a.camera} and {b.camera}: {how}",
                         float(a.times[rows[-1]]), camera=b.camera)  # fmt: skip
    rig = TwoViewGeometry.from_essac(result, *sizes) if result.f1 is not None else None
    estimated = (rig is not None and not typical and (focals is None or focals[0] is None),
                 rig is not None and not typical and (focals is None or focals[1] is None))  # fmt: skip
    return _Pair(b, off, result.F, tau, rig, "self-calibrated" if rig is not None else
                 "self-calibrated, no plausible focal length", estimated)  # fmt: skip


def _typical_focals(cfg, sizes, focals) -> tuple[float, float] | None:
    """Each unknown focal length at the focal prior's centre (a typical phone's), the known ones
    kept; None without a prior or when both are known."""
    known = focals or (None, None)
    if cfg.focal_prior is None or None not in known:
        return None
    f1, f2 = (k if k is not None else cfg.focal_prior.focal(*size) for k, size in zip(known, sizes, strict=True))
    return f1, f2


def _typical_fallback(result: EssacResult, refit, a: CameraTrack, b: CameraTrack, sizes, tracks, typical):
    """(result, None) while the images' focal lengths hold: plausible, and the subject's limbs
    rigid through them (`MAX_BONE_SPREAD`, the check the pair faces later). Else the pair refitted
    with the unknown focal lengths held at a typical phone's, if its limbs are more rigid than
    the estimate's: (that, `typical`), reported. On two phones of the real clip their focal lengths
    came out implausible, or plausible and wrong, where a phone's typical focal length gives arm
    angles within a few degrees of the calibration file's (docs/multiview.md)."""
    spread = _bone_spread(TwoViewGeometry.from_essac(result, *sizes), *tracks) if result.f1 is not None else np.inf
    if spread <= MAX_BONE_SPREAD:
        return result, None
    try:
        held = refit()
    except DegenerateCorrespondences:
        return result, None
    held_spread = _bone_spread(TwoViewGeometry.from_essac(held, *sizes), *tracks)
    if not held_spread < spread:
        return result, None
    why = ("gave no plausible focal length" if result.f1 is None else
           f"gave f1 = {result.f1:.0f} px, f2 = {result.f2:.0f} px, through which the subject's limbs vary by "
           f"{spread:.0%}")  # fmt: skip
    yield MultiviewIssue("focal_assumed", f"cameras {a.camera} and {b.camera}: the images {why}; held at a "
                         f"typical phone's focal length instead (the focal prior's centre): f1 = {held.f1:.0f} px, "
                         f"f2 = {held.f2:.0f} px, the limbs vary by {held_spread:.0%}", camera=b.camera)  # fmt: skip
    return held, typical


def _prior_note(cfg, focals) -> str:
    """The focal prior's description when it applies (some focal length is not known), else ""."""
    unknown = focals is None or None in focals
    return cfg.focal_prior.describe() if cfg.focal_prior is not None and unknown else ""


def _focal_source(focals, prior: str) -> str:
    """Where the pair's focal lengths came from, for its `self_calibrated` issue."""
    if focals is not None and None not in focals:
        return "declared or held, not estimated"
    held = "" if focals is None else "; the other held (declared, or from an earlier pair)"
    return f"estimated from the images{' and ' + prior if prior else ' alone'}{held}"


def _plausible(result: EssacResult, refit, a: CameraTrack, b: CameraTrack, sizes, focals, typical: bool = False):
    """`result` when its estimated focal lengths are plausible (`focal.plausible_focals`), else
    a refit with fewer unknowns: one field of view for both cameras, or an estimated focal
    held at the known one's field of view; without a plausible refit, F alone (correction, no
    3D; with `typical`, `_typical_fallback` tries a typical phone's focal length next). Each
    rejection is reported with what Taiso fell back to."""
    known = focals or (None, None)
    names = (a.camera, b.camera)
    bad = [
        i
        for i, f in enumerate((result.f1, result.f2))
        if known[i] is None and (f is None or not is_plausible(f, *sizes[i]))
    ]
    if not bad:
        return result
    rejected = "; ".join(
        f"camera {names[i]}'s focal length came out {(result.f1, result.f2)[i]:.0f} px, outside the plausible "
        f"{plausible_focals(*sizes[i])[0]:.0f}-{plausible_focals(*sizes[i])[1]:.0f} px "
        f"({PLAUSIBLE_FOCAL[0]:g}-{PLAUSIBLE_FOCAL[1]:g}x its image diagonal)" for i in bad)  # fmt: skip
    ratio = np.hypot(*sizes[1]) / np.hypot(*sizes[0])
    kw: dict[str, Any]
    if known == (None, None):
        how, kw = "one field of view for both cameras", {"tied": True}
    elif known[0] is not None:
        how, kw = f"camera {b.camera} at camera {a.camera}'s field of view", {"known": (known[0], known[0] * ratio)}
    else:
        how, kw = f"camera {a.camera} at camera {b.camera}'s field of view", {"known": (known[1] / ratio, known[1])}
    try:
        refit_result = refit(**kw)
    except DegenerateCorrespondences:
        refit_result = None
    if refit_result is not None and all(is_plausible(f, *size) for f, size in
                                        zip((refit_result.f1, refit_result.f2), sizes, strict=True)):  # fmt: skip
        yield MultiviewIssue("focal_implausible", f"{rejected}: rejected; re-calibrated with {how}: f1 = "
                             f"{refit_result.f1:.0f} px, f2 = {refit_result.f2:.0f} px", camera=b.camera)  # fmt: skip
        return refit_result
    then = "trying a typical phone's focal length" if typical else f"camera {b.camera} corrects keypoints only (no 3D)"
    yield MultiviewIssue("focal_implausible", f"{rejected}: rejected, and {how} gave no plausible one either: "
                         f"{then}", camera=b.camera)  # fmt: skip
    return EssacResult(
        F=result.F,
        inliers=result.inliers,
        sigma=result.sigma,
        threshold=result.threshold,
        evaluations=result.evaluations,
    )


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


def _seen(points: np.ndarray) -> np.ndarray:
    """(T, P) the camera really saw the person (some joint observed)."""
    return np.isfinite(points).all(-1).any(-1)


def _unswap_others(pairs: list[_Pair], times: np.ndarray, p_ref: np.ndarray, raw: dict[int, np.ndarray]):
    """Find and undo id swaps between two non-reference cameras (each pair's F is against the
    reference, so such frames fit the other camera's F); raw is changed in place."""

    def matched(points: np.ndarray, F: np.ndarray) -> np.ndarray:
        return gather(points, associate(F, p_ref, points, gate=np.inf))

    for i, j in itertools.combinations(sorted(raw), 2):
        a, b = pairs[i], pairs[j]
        assert a.F is not None and b.F is not None  # raw holds the calibrated pairs only
        swapped = checks.exchanged_frames(
            a.F,
            b.F,
            p_ref,
            matched(raw[i], a.F),
            matched(raw[j], b.F),
            matched(raw[i], b.F),
            matched(raw[j], a.F),
            max(a.tau, b.tau),
        )
        for start, stop in checks.runs(swapped):
            yield MultiviewIssue(
                "cameras_swapped",
                f"frames {start}-{stop - 1} fit cameras {a.track.camera} and "
                f"{b.track.camera} with their ids exchanged: swapped back",
                float(times[start]),
                camera=b.track.camera,
            )
        if swapped.any():
            n = min(raw[i].shape[1], raw[j].shape[1])
            raw[i][swapped, :n], raw[j][swapped, :n] = raw[j][swapped, :n], raw[i][swapped, :n].copy()


def _track(cfg: MultiviewConfig, ref: CameraTrack, pairs: list[_Pair],
           subject: int) -> Iterator[MultiviewIssue | MultiviewRecord]:  # fmt: skip
    """Records of every frame and reference person from the reference and the calibrated pairs.

    The stages below, in order, each return (value, issues); a stage's issues are yielded when it
    ends, the records last."""
    (p_ref, raw), issues = _unswapped(ref, pairs)
    yield from issues
    used, issues = _paired(cfg, ref, pairs, p_ref, raw, subject)
    yield from issues
    views, issues = _corrected(cfg, ref, used, p_ref, subject)
    yield from issues
    points, angles = _triangulated(cfg, views)
    yield from _records(ref, views, points, angles)


def _unswapped(ref: CameraTrack, pairs: list[_Pair]) -> tuple[tuple[np.ndarray, dict[int, np.ndarray]],
                                                                list[MultiviewIssue]]:  # fmt: skip
    """Stage 1, the views on the reference's clock with camera id swaps undone.

    INPUTS: the reference track; the pairs (those with an F are used).
    OUTPUTS: the reference's keypoints (T, P, 17, 2) and, per used pair's index, its camera's
    keypoints resampled onto the reference's timestamps and padded to at least P people, with
    frames that fit the reference (or another camera) with ids exchanged swapped back;
    `cameras_swapped` issues."""
    people = ref.keypoints.shape[1]
    p_ref = ref.keypoints.copy()
    raw: dict[int, np.ndarray] = {}
    issues: list[MultiviewIssue] = []
    for i, pair in enumerate(pairs):
        if pair.F is None:
            continue
        b = pair.track
        raw[i] = _padded(resample(b, ref.times + pair.offset, 1.5 * _period(b)), max(people, b.people))
        direct = gather(raw[i], associate(pair.F, p_ref, raw[i], gate=np.inf))
        exchanged = gather(raw[i], associate(pair.F.T, p_ref, raw[i], gate=np.inf))
        swapped = checks.swapped_frames(pair.F, p_ref, direct, pair.tau, exchanged)
        issues += [MultiviewIssue("cameras_swapped", f"frames {start}-{stop - 1} fit cameras {ref.camera} and "
                                  f"{b.camera} with their ids exchanged: swapped back",
                                  float(ref.times[start]), camera=b.camera)
                   for start, stop in checks.runs(swapped)]  # fmt: skip
        if swapped.any():
            p_ref[swapped], raw[i][swapped, :people] = raw[i][swapped, :people], p_ref[swapped].copy()
    issues += _unswap_others(pairs, ref.times, p_ref, raw)
    return (p_ref, raw), issues


_Used = list[tuple[_Pair, np.ndarray, TwoViewGeometry | None]]  # pair, its points, its metric rig


def _paired(cfg: MultiviewConfig, ref: CameraTrack, pairs: list[_Pair], p_ref: np.ndarray,
            raw: dict[int, np.ndarray], subject: int) -> tuple[_Used, list[MultiviewIssue]]:  # fmt: skip
    """Stage 2, each calibrated camera's people matched to the reference's and its geometry checked.

    INPUTS: the pairs, the reference's keypoints and stage 1's views.
    OUTPUTS: (pair, its keypoints matched to the reference's person slots, its metric rig or None
    for correction only) per camera kept; a pair whose reconstruction's limb lengths vary too much
    is left out (its F set to None); a self-calibrated rig is scaled by the subject's limbs.
    Issues: `geometry_unreliable`, `scale` (once), `no_scale`, then one `camera_status` per camera."""
    used: _Used = []
    issues: list[MultiviewIssue] = []
    for i, pair in enumerate(pairs):
        if pair.F is None:
            continue
        p_cam = gather(raw[i], associate(pair.F, p_ref, raw[i], gate=4.0 * pair.tau))
        fixed = correct(pair.F, p_ref, p_cam, pair.tau)
        rig = pair.rig
        if rig is not None:
            spread = _bone_spread(rig, fixed.p1, fixed.p2)
            if not spread <= MAX_BONE_SPREAD:
                # A file's geometry is the user's, usually right: then the keypoints are to blame.
                filed = pair.how.startswith("calibration file")
                cause = (f"camera {pair.track.camera}'s keypoints do not fit camera {ref.camera}'s through the "
                         "calibration file (a person seen from behind or cut off, or a file of another set-up)"
                         if filed else "the self-calibration is wrong")  # fmt: skip
                issues.append(
                    MultiviewIssue(
                        "geometry_unreliable",
                        f"limb lengths of the reconstruction from cameras {ref.camera} and {pair.track.camera} "
                        f"vary by {spread:.0%} (more than {MAX_BONE_SPREAD:.0%}): {cause}; "
                        f"camera {pair.track.camera} is left out",
                        camera=pair.track.camera,
                    )
                )
                pair.F, pair.how = None, f"its {'keypoints' if filed else 'calibration'} failed the limb-length check"
                continue
        if rig is not None and not rig.metric:
            rig, issue = _scaled_rig(cfg, pair, rig, fixed.p1, fixed.p2, p_cam, subject)
            if issue.code != "scale" or not any(x.code == "scale" for x in issues):
                issues.append(issue)
        used.append((pair, p_cam, rig))
    issues += _camera_status(ref, pairs, used)
    return used, issues


def _scaled_rig(cfg: MultiviewConfig, pair: _Pair, rig: TwoViewGeometry, p1: np.ndarray, p2: np.ndarray,
                p_cam: np.ndarray, subject: int) -> tuple[TwoViewGeometry | None, MultiviewIssue]:  # fmt: skip
    """A self-calibrated rig in metres from the subject's limbs, with the `scale` issue; None and
    `no_scale` when no limb gives the scale (the camera then corrects only)."""
    try:
        # Every two-view frame of the subject votes (medians): the scale of the whole session.
        both = _seen(p1) & _seen(p_cam)
        seen = np.where(both[..., None, None], rig.triangulate(p1, p2), np.nan)
        return rig.scaled(limb_scale(seen[:, subject], _limbs(cfg))), MultiviewIssue(
            "scale", f"metric scale of the self-calibrated cameras from {_scale_source(cfg)}"
        )
    except ValueError as exc:
        return None, MultiviewIssue("no_scale", f"{exc}; camera {pair.track.camera} corrects, no 3D",
                                    camera=pair.track.camera)  # fmt: skip


@dataclass
class _Views:
    """Stage 3's corrected views: the reference first, then every camera kept."""

    names: tuple[str, ...]
    q: np.ndarray  # (V, T, P, 17, 2) corrected, smoothed points
    replaced: np.ndarray  # (V, T, P, 17) points the correction or the track check replaced
    seen: np.ndarray  # (V, T, P) the camera really saw the person
    in_3d: list[int]  # views with a metric rig (the reference, 0, first)
    rigs: list[TwoViewGeometry]  # the rig of each of in_3d[1:]


def _corrected(cfg: MultiviewConfig, ref: CameraTrack, used: _Used, p_ref: np.ndarray,
               subject: int) -> tuple[_Views, list[MultiviewIssue]]:  # fmt: skip
    """Stage 3, every view corrected against all the others, the cameras refined together.

    INPUTS: the reference's keypoints and stage 2's cameras.
    OUTPUTS: the corrected views (eqs. 4.7-4.10; corrected again with the jointly refined
    geometry when the self-calibrated cameras could be refined), points that jump off their
    joint's track replaced by its local fit; a `cameras_refined` issue when refined."""
    views = [p_ref] + [p for _, p, _ in used]
    rigs = [rig for _, _, rig in used]
    names = (ref.camera, *(pair.track.camera for pair, _, _ in used))
    fundamentals, taus = _pairwise_geometry(used)
    fixed = correct_views(np.stack(views), fundamentals, taus)
    q, replaced = fixed.points, fixed.replaced  # (V, T, P, 17, 2), (V, T, P, 17)
    # A camera counts for a person where it really saw them: predictions fill joints, not dropouts.
    seen = np.stack([_seen(q[0])] + [_seen(p) for p in views[1:]])  # (V, T, P)
    in_3d = [0] + [v for v, rig in enumerate(rigs, start=1) if rig is not None]
    free = [i for i, v in enumerate(in_3d) if v and not used[v - 1][0].how.startswith("calibration file")]
    metric = [rig for rig in rigs if rig is not None]
    # Focal lengths ESSAC estimated (none declared or filed) are refined with the poses; the
    # reference's only while no camera's pose is held by a calibration file.
    ref_free = any(p.estimated[0] for p, _, _ in used) and len(free) == len(in_3d) - 1
    focals = tuple(i for i, v in enumerate(in_3d) if (ref_free if v == 0 else used[v - 1][0].estimated[1]))
    refined = _refined(cfg, metric, q[in_3d], replaced[in_3d], seen[in_3d], free, subject, focals,
                       tuple(names[v] for v in in_3d))  # fmt: skip
    issues = []
    if refined is not None:
        cams, message = refined
        issues.append(MultiviewIssue("cameras_refined", message))
        metric = [
            TwoViewGeometry(cams.K[0], cams.K[i], cams.R[i], cams.t[i], metric=True) for i in range(1, len(in_3d))
        ]
        for i, v in enumerate(in_3d[1:], start=1):
            fundamentals[(0, v)] = cams.fundamental(0, i)
            for j, w in enumerate(in_3d[1:i], start=1):
                fundamentals[(w, v)] = cams.fundamental(j, i)
        fixed = correct_views(np.stack(views), fundamentals, taus)
        q, replaced = fixed.points, fixed.replaced
        seen[0] = _seen(q[0])
    q, replaced = _smoothed(q, replaced)
    return _Views(names, q, replaced, seen, in_3d, metric), issues


def _pairwise_geometry(used: _Used) -> tuple[dict[tuple[int, int], np.ndarray], dict[tuple[int, int], float]]:
    """The fundamental matrix and τ of every pair of views (view 0: the reference) that has one:
    each camera against the reference, and two metric cameras against each other."""
    fundamentals: dict[tuple[int, int], np.ndarray] = {}
    taus: dict[tuple[int, int], float] = {}
    for v, (pair, _, rig) in enumerate(used, start=1):
        assert pair.F is not None
        fundamentals[(0, v)], taus[(0, v)] = pair.F, pair.tau
        for w in range(1, v):
            other = used[w - 1][2]
            if rig is not None and other is not None:
                fundamentals[(w, v)] = ViewSet.from_pairs([other, rig]).fundamental(1, 2)
                taus[(w, v)] = 0.5 * (pair.tau + used[w - 1][0].tau)
    return fundamentals, taus


def _triangulated(cfg: MultiviewConfig, views: _Views) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Stage 4, 3D points and arm angles.

    INPUTS: stage 3's views. OUTPUTS: (T, P, 17, 3) points triangulated over every metric view that
    saw the person, and (T, P, 2, 4) SSGA arm angles (None without an optimiser); both None with
    one metric view. No issues."""
    if len(views.in_3d) <= 1:
        return None, None
    cams = ViewSet.from_pairs(views.rigs)
    masked = np.where(views.seen[views.in_3d][..., None, None], views.q[views.in_3d], np.nan)
    points = cams.triangulate_in_front(masked)  # (T, P, 17, 3)
    return points, None if cfg.ssga is None else _arm_angles(cfg, cams, masked, points)


def _records(ref: CameraTrack, views: _Views, points: np.ndarray | None,
             angles: np.ndarray | None) -> Iterator[MultiviewRecord]:  # fmt: skip
    """Stage 5, one record per frame and reference person the reference saw (in its clock, frame
    numbers and slots), with the views that saw the person; 3D where two or more did. No issues."""
    t_count, people = ref.keypoints.shape[:2]
    q, seen = views.q, views.seen
    three_d = seen[views.in_3d].sum(0) >= 2  # (T, P)
    for k in range(t_count):
        for p in range(people):
            if not np.isfinite(q[0, k, p]).any():
                continue
            v_used = [0] + [v for v in range(1, len(views.names)) if seen[v, k, p]]
            yield MultiviewRecord(
                t=float(ref.times[k]),
                frame=int(ref.frames[k]),
                person=p,
                views=tuple(views.names[v] for v in v_used),
                keypoints=q[v_used, k, p],
                replaced=views.replaced[v_used, k, p],
                points3d=points[k, p] if (points is not None and three_d[k, p]) else None,
                angles=None if angles is None else angles[k, p],
            )


def _smoothed(q: np.ndarray, replaced: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, T, P, 17, 2) corrected points with those that jump off their joint's track replaced
    by the track's local fit (`track_jumps`), and the updated replaced mask.

    An outlier moved along its epipolar line passes every epipolar test, and with two views
    nothing else judges it; its own track, over `TRACK_WINDOW` frames either side, does.
    Looking ahead makes this offline (live use would lag those frames)."""
    q, replaced = q.copy(), replaced.copy()
    v_count, t_count, people = q.shape[:3]
    for v in range(v_count):
        flat = q[v].reshape(t_count, people * NUM_JOINTS, 2)
        jumps, fit = track_jumps(flat)
        flat[jumps] = fit[jumps]
        q[v] = flat.reshape(q[v].shape)
        replaced[v] |= jumps.reshape(replaced[v].shape)
    return q, replaced


def _refined(cfg, rigs: list[TwoViewGeometry], q, replaced, seen, free: list[int], subject: int,
             focals: tuple[int, ...] = (), names: tuple[str, ...] = ()) -> tuple[ViewSet, str] | None:  # fmt: skip
    """All 3D cameras refined together (`views.refine`; the estimated focal lengths of the views
    `focals` too, then on up to `FOCAL_REFINE_FRAMES`) on up to `REFINE_FRAMES` frames of
    corrected, not replaced points that neither jump off their track nor sit on a limb whose
    length jumps (`track_jumps`, `limb_jumps`), then scaled by the limbs again, and what it
    changed (cameras named by `names`); None when nothing is to be refined (no self-calibrated
    camera, too few common frames). Refined focal lengths outside the plausible range are not
    accepted: the poses are then refined with the pairs' focal lengths."""
    frames = np.flatnonzero(seen.sum(0).max(-1) >= 2)
    if not rigs or not free or len(frames) < MIN_FRAMES:
        return None
    cams = ViewSet.from_pairs(rigs)
    trusted = np.where((seen[..., None] & ~replaced)[..., None], q, np.nan)  # (V, T, P, 17, 2)
    # Points the correction kept because they lie along their epipolar line jump off their track.
    v_count, t_count, people = trusted.shape[:3]
    jumps = np.stack([track_jumps(v.reshape(t_count, people * NUM_JOINTS, 2))[0] for v in trusted])
    trusted[jumps.reshape(trusted.shape[:-1])] = np.nan
    count = FOCAL_REFINE_FRAMES if focals else REFINE_FRAMES
    rows = frames[np.linspace(0, len(frames) - 1, min(len(frames), count)).astype(int)]
    pix = trusted[:, rows].reshape(v_count, len(rows), people * NUM_JOINTS, 2)
    bones = _pairs(trusted[0, rows], trusted[0, rows])[2]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pix[:, limb_jumps(cams.triangulate(pix), bones)] = np.nan  # and those on a limb that changes length
        before = float(np.nanmedian(reprojection_errors(cams, pix)))
        start = cams
        cams = refine(start, pix, free, bones, free_focals=focals, max_evaluations=60 if focals else 30,
                      focal_prior=cfg.focal_prior)  # fmt: skip
        # Self-calibrated K has its principal point at the image centre: the size is 2 x (cx, cy).
        implausible = [v for v in focals if not is_plausible(cams.K[v][0, 0], 2 * cams.K[v][0, 2], 2 * cams.K[v][1, 2])]
        if implausible:
            cams = refine(start, pix, free, bones)
        after = float(np.nanmedian(reprojection_errors(cams, pix)))
        points = cams.triangulate(pix).reshape(len(rows), people, NUM_JOINTS, 3)
    try:
        factor = limb_scale(points[:, subject], _limbs(cfg))
    except ValueError:  # no bone in two views: keep the pairs' own geometry
        return None
    cams = ViewSet(cams.K, cams.R, tuple(t * factor for t in cams.t))
    focal = ""
    if focals and implausible:
        focal = "; refined focal lengths outside the plausible range, kept the pairs' ones"
    elif focals:
        label = names or tuple(f"view {v}" for v in range(len(cams.K)))
        focal = "; focal lengths " + ", ".join(f"{label[v]} {start.K[v][0, 0]:.0f} -> {cams.K[v][0, 0]:.0f} px"
                                               for v in focals)  # fmt: skip
        focal += f" (with {cfg.focal_prior.describe()})" if cfg.focal_prior is not None else " (the images alone)"
    return cams, (f"cameras refined together on {len(rows)} frames: median reprojection error "
                  f"{before:.2f} px -> {after:.2f} px{focal}")  # fmt: skip


def _camera_status(ref: CameraTrack, pairs: list[_Pair], used) -> Iterator[MultiviewIssue]:
    """One `camera_status` per camera: 3D, correction only, or left out, and why."""
    kept = {pair.track.camera: rig for pair, _, rig in used}
    any_3d = any(rig is not None for rig in kept.values())
    role = "3d" if any_3d else "correction" if kept else "left_out"
    yield MultiviewIssue("camera_status", f"camera {ref.camera}: the reference camera ({role})",
                         camera=ref.camera, status="3d" if any_3d else "correction")  # fmt: skip
    for pair in pairs:
        cam = pair.track.camera
        if cam not in kept:
            why = pair.how or "it could not be calibrated"
            yield MultiviewIssue("camera_status", f"camera {cam}: left out ({why})", camera=cam, status="left_out")
        elif kept[cam] is not None:
            yield MultiviewIssue("camera_status", f"camera {cam}: correction and 3D ({pair.how})",
                                 camera=cam, status="3d")  # fmt: skip
        else:
            yield MultiviewIssue("camera_status", f"camera {cam}: correction only, no 3D ({pair.how}, "
                                 "no focal length or scale)", camera=cam, status="correction")  # fmt: skip


def _bone_spread(rig: TwoViewGeometry, p1: np.ndarray, p2: np.ndarray) -> float:
    """Median relative deviation of the arm bones' triangulated lengths from their medians:
    a few per cent for a right geometry, tens of per cent for a wrong one."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lengths = bone_lengths(rig.triangulate(p1, p2), ARM_BONES)
        rel = np.abs(lengths / np.nanmedian(lengths, axis=0) - 1.0)
        return float(np.nanmedian(rel))


def _arm_angles(cfg, cams: ViewSet, pixels: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(T, P, 2, 4) SSGA angles against every view that saw the person (the others weigh zero;
    with one view left it is a one-view perspective fit about the last triangulated shoulders).

    pixels: (V, T, P, 17, 2), NaN where a view did not see the person; points: (T, P, 17, 3)."""
    t_count, people = points.shape[:2]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lengths = np.nanmedian(bone_lengths(points, ARM_BONES), axis=0)  # (P, 4)
    lengths = np.where(np.isfinite(lengths), lengths, _limbs(cfg))
    lengths = lengths.reshape(people, 2, 2).transpose(0, 2, 1)  # (P, side, [l1, l2])
    optimiser = SSGA(cfg.ssga, seed=cfg.seed)
    shoulders = np.full((people, 2, 3), np.nan)
    out = np.full((t_count, people, 2, 4), np.nan)
    for k in range(t_count):
        fresh = points[k][:, ARM_JOINTS[:, 0]]  # (P, 2, 3); NaN unless two views saw it
        shoulders = np.where(np.isfinite(fresh), fresh, shoulders)
        obs = arm_observation(cams, pixels[:, k], np.nan_to_num(shoulders), lengths)
        known = np.isfinite(shoulders).all(-1)  # (P, 2)
        active = known.reshape(-1) & (obs.weight.sum((1, 2)) > 0)
        best = optimiser.solve(obs, None, active)
        out[k] = np.where(active.reshape(people, 2)[..., None], best.reshape(people, 2, 4), np.nan)
    return out
