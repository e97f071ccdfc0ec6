"""Multi-view benchmark (issue 3): F and ESSAC against OpenCV, Fig. 4.8, self-calibration, the
Table 4.4 protocol, two-view 3D accuracy, 3D with 2-4 cameras, self-calibration against the true
cameras (several body sizes), against the second camera's yaw and on the real four-camera clip
(all four, and in twos as a centre's two phones), clock alignment and speed.

Run: .venv/bin/python bench/multiview.py [--quick] [--sections ...] [--yaws 15,30,45,60,90]
Data: the thesis poses 1-3 rendered by server/estimation/synthetic.py into two cameras (SPEC §7:
eq. 4.23 intrinsics, person 2 m in front of camera 0; camera 1 turned 15° about the vertical on a
circle about the person and 0.3 m lower), with the renderer's noise and outliers (a joint moved
24-80 px in a random direction). Every table prints our figure next to the named baseline,
measured in the same process on the same data.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import Case, errors, run, table
from server.estimation import synthetic as S
from server.estimation.body_measures import BodyMeasures
from server.estimation.dtw import dtw
from server.estimation.keypoints import ARM_JOINTS
from server.estimation.multiview import (
    MultiviewConfig,
    MultiviewIssue,
    MultiviewRecord,
    estimate_multiview,
)
from server.estimation.multiview.correction import correct
from server.estimation.multiview.correspondences import (
    CameraTrack,
    camera_tracks,
    estimate_offset,
)
from server.estimation.multiview.essac import essac
from server.estimation.multiview.estimate import _fundamental
from server.estimation.multiview.focal import bougnoux, is_plausible
from server.estimation.multiview.fundamental import eight_point, sampson_distance
from server.estimation.multiview.rig import Camera
from server.estimation.multiview.triangulation import bone_lengths, triangulate
from server.estimation.multiview.two_view import ARM_BONES, TwoViewGeometry, limb_scale
from server.estimation.optimisers import SSGA, SSGAConfig
from server.estimation.templates import load_template
from server.protocol.stream import FORMAT_NAME, FORMAT_VERSION, Stream

POSES = ("pose1", "pose2", "pose3")
THESIS_44 = {"without": (21.12, 41.70, 188.08), "with": (15.11, 19.29, 23.78)}
FOCAL = S.THESIS_FOCAL


def cameras(yaw: float = 15.0) -> list[S.Camera]:
    side = S.second_view(yaw)
    return [S.Camera(), S.Camera(id="cam1", rotation=side.rotation, translation=side.translation + [0, 0.3, 0])]


def rig(cams: list[S.Camera]) -> TwoViewGeometry:
    mv = [Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams]
    return TwoViewGeometry.from_cameras(*mv)


def pose_angles(pose: str, lead_in: bool) -> tuple[np.ndarray, int]:
    tpl = load_template(pose).angles
    if not lead_in:
        return tpl, 0
    lead = S.tpose_lead_in(tpl[0], 2.0)
    return np.concatenate([lead, tpl]), len(lead)


def correspondences(pose, frames, noise, outliers, seed, yaw=15.0):
    """(T, 17, 2) pairs from `frames` template frames, clean pairs and the corruption mask."""
    angles, _ = pose_angles(pose, lead_in=False)
    idx = np.linspace(0, len(angles) - 1, frames).round().astype(int)
    cams = cameras(yaw)
    r = S.render(angles[idx], cams, noise_px=noise, outlier_rate=outliers, seed=seed)
    corrupt = r.outlier[0] | r.outlier[1]
    return r.keypoints[0, ..., :2], r.keypoints[1, ..., :2], r.clean[0], r.clean[1], corrupt, cams


# --- 1. F estimation against OpenCV -------------------------------------------------------------
def f_methods(pp):
    def ours_8pt(p1, p2):
        return eight_point(p1.reshape(-1, 2), p2.reshape(-1, 2)), None

    def ours_essac(p1, p2):
        res = essac(p1, p2, rng=np.random.default_rng(0))
        return res.F, res.inliers.reshape(-1)

    def ours_essac_focal(p1, p2):
        res = essac(p1, p2, pp, pp, ARM_BONES, rng=np.random.default_rng(0))
        return res.F, res.inliers.reshape(-1)

    def opencv(method, **kw):
        def fit(p1, p2):
            F, mask = cv2.findFundamentalMat(p1.reshape(-1, 2), p2.reshape(-1, 2), method, **kw)
            return F[:3], (None if mask is None or method == cv2.FM_8POINT else mask.ravel() > 0)

        return fit

    return {
        "8-point (ours, all pairs)": ours_8pt,
        "ESSAC (F only)": ours_essac,
        "ESSAC (F + focal lengths)": ours_essac_focal,
        "OpenCV FM_8POINT": opencv(cv2.FM_8POINT),
        "OpenCV FM_RANSAC": opencv(cv2.FM_RANSAC, ransacReprojThreshold=3.0, confidence=0.99),
        "OpenCV FM_LMEDS": opencv(cv2.FM_LMEDS, confidence=0.99),
        "OpenCV USAC_MAGSAC": opencv(cv2.USAC_MAGSAC, ransacReprojThreshold=3.0, confidence=0.99),
    }


def timed(fn, *args, **kwargs) -> float:
    """Milliseconds one call takes."""
    t0 = time.perf_counter()
    fn(*args, **kwargs)
    return 1000 * (time.perf_counter() - t0)


def bench_f(seeds: int) -> dict[str, float]:
    pp = np.array([602.0, 602.0])
    rows, times = [], {}
    warm = correspondences(POSES[0], 40, 1.0, 0.2, 0)
    essac(warm[0], warm[1])  # numba's compiled kernel loads on first use: not part of a refit
    for name, fit in f_methods(pp).items():
        stats = []
        for seed in range(seeds):
            p1, p2, c1, c2, corrupt, _ = correspondences(POSES[seed % 3], 40, 1.0, 0.2, seed)
            t0 = time.perf_counter()
            F, inl = fit(p1, p2)
            ms = 1000 * (time.perf_counter() - t0)
            bad = corrupt.reshape(-1)
            noisy = sampson_distance(F, p1.reshape(-1, 2), p2.reshape(-1, 2))[~bad]
            clean = sampson_distance(F, c1.reshape(-1, 2), c2.reshape(-1, 2))
            if inl is None:
                prec = rec = np.nan
            else:
                rejected = ~inl
                prec = (rejected & bad).sum() / max(rejected.sum(), 1)
                rec = (rejected & bad).sum() / max(bad.sum(), 1)
            stats.append([np.median(noisy), np.median(clean), prec, rec, ms])
        s = np.nanmedian(np.array(stats, dtype=float), axis=0)
        times[name] = s[4]
        rows.append([name, *[float(v) for v in s]])
    # Refits timed interleaved with MAGSAC case by case (a shared machine's load hits both alike):
    # the same cameras, 40 other frames, cold and seeded by the last fit; 3 rounds.
    cold, seeded, magsac = [], [], []
    for _ in range(3):
        for seed in range(seeds):
            p1, p2, *_ = correspondences(POSES[seed % 3], 40, 1.0, 0.2, seed)
            q1, q2, *_ = correspondences(POSES[seed % 3], 40, 1.0, 0.2, seed + 100)
            last = essac(p1, p2, rng=np.random.default_rng(0)).F
            magsac.append(timed(cv2.findFundamentalMat, q1.reshape(-1, 2), q2.reshape(-1, 2), cv2.USAC_MAGSAC, 3.0))
            cold.append(timed(essac, q1, q2, rng=np.random.default_rng(1)))
            seeded.append(timed(essac, q1, q2, rng=np.random.default_rng(1), previous=last))
    times["ESSAC refit"], times["ESSAC seeded"] = float(np.median(cold)), float(np.median(seeded))
    times["ratio cold"] = float(np.median(np.array(cold) / np.array(magsac)))
    times["ratio seeded"] = float(np.median(np.array(seeded) / np.array(magsac)))
    times["MAGSAC refit"] = float(np.median(magsac))
    print("\n## F from 40 frames, σ = 1 px, 20 % outliers (median over", seeds, "runs)")
    print(table(rows, ["method", "Sampson true inliers px", "Sampson vs clean px", "precision", "recall", "ms"]))
    return times


# --- 2. Fig. 4.8: error against frames used ---------------------------------------------------
def bench_frames(seeds: int) -> None:
    counts = (10, 20, 30, 40, 60, 80, 120)
    rows = []
    for n in counts:
        clean_err, essac_err = [], []
        for seed in range(seeds):
            pose = POSES[seed % 3]
            angles, _ = pose_angles(pose, lead_in=False)
            cams = cameras()
            r = S.render(angles, cams, noise_px=1.0, outlier_rate=0.2, seed=seed)
            q = S.render(angles, cams, noise_px=1.0, seed=seed)
            c1, c2 = r.clean[0].reshape(-1, 2), r.clean[1].reshape(-1, 2)
            step = max(1, len(angles) // n)
            rows_ = np.arange(0, len(angles), step)[:n]
            F8 = eight_point(q.keypoints[0, rows_, :, :2].reshape(-1, 2), q.keypoints[1, rows_, :, :2].reshape(-1, 2))
            clean_err.append(np.median(sampson_distance(F8, c1, c2)))
            try:
                Fe = essac(r.keypoints[0, rows_, :, :2], r.keypoints[1, rows_, :, :2], rng=np.random.default_rng(0)).F
                essac_err.append(np.median(sampson_distance(Fe, c1, c2)))
            except ValueError:
                essac_err.append(np.nan)
        rows.append([n, float(np.median(clean_err)), float(np.nanmedian(essac_err))])
    print("\n## Fig. 4.8: median Sampson error of all clean pairs against the frames used (σ = 1 px)")
    print(table(rows, ["frames", "8-point, no outliers", "ESSAC, 20 % outliers"]))


# --- 3. Self-calibration ---------------------------------------------------------------------
def bench_focal(seeds: int) -> None:
    rows = []
    pp = np.array([602.0, 602.0])
    for yaw in (15.0, 30.0):
        for outliers in (0.0, 0.2):
            es, bo, bo8 = [], [], []
            for seed in range(seeds):
                p1, p2, *_ = correspondences(POSES[seed % 3], 40, 1.0, outliers, seed, yaw)
                res = essac(p1, p2, pp, pp, ARM_BONES, rng=np.random.default_rng(seed))
                es.append([res.f1, res.f2])
                cons = essac(p1, p2, rng=np.random.default_rng(seed)).F
                bo.append(bougnoux(cons, pp, pp))
                bo8.append(bougnoux(eight_point(p1.reshape(-1, 2), p2.reshape(-1, 2)), pp, pp))
            for name, f in (("ESSAC", es), ("Bougnoux on ESSAC's F", bo), ("Bougnoux on 8-point F", bo8)):
                err = np.abs(np.array(f, dtype=float) / FOCAL - 1) * 100
                err = np.where(np.isfinite(err), err, np.inf)
                q1, q3 = np.percentile(err, [25, 75], method="nearest")  # inf: no focal length
                med = float(np.median(err))
                rows.append([f"{yaw:.0f}°", f"{outliers:.0%}", name, med, med / 5.0, f"{q1:.1f}-{q3:.1f}",
                             float((err < 5).mean() * 100)])  # fmt: skip
    print(f"\n## Focal length from 40 frames at σ = 1 px (truth {FOCAL} px; {seeds} runs, both cameras)")
    print(table(rows, ["yaw", "outliers", "method", "median |error| %", "/ 5 % target", "quartiles %",
                       "runs within 5 % (%)"]))  # fmt: skip


# --- 4. Table 4.4 and 5. 3D accuracy -------------------------------------------------------------
def stream_of(angles, cams, noise, outliers, seed):
    r = S.render(angles, cams, noise_px=noise, outlier_rate=outliers, seed=seed)
    header, lines = S.to_stream([r], cams)
    return r, Stream(header, lines, [])


def two_view(stream, ssga):
    cfg = MultiviewConfig(ssga=ssga, offset=0.0, body=S.Body().measures())
    return [i for i in estimate_multiview(stream, cfg) if isinstance(i, MultiviewRecord)]


def corrected_case(pose, angles, start, r, records, cams) -> Case:
    kp = np.full((len(angles), 17, 3), np.nan)
    for rec in records:
        xy = rec.keypoints[0]
        kp[rec.frame, :, :2] = xy
        kp[rec.frame, :, 2] = np.where(np.isfinite(xy).all(-1), 0.9, 0.0)
    cam = cams[0]
    return Case(pose, angles, start, kp, cam.to_camera(r.arms_world), cam, S.Body())


def arm_error_pct(records, r, start, about_shoulder: bool) -> float:
    rows = [x for x in records if x.points3d is not None and x.frame >= start]
    if not rows:  # not calibrated (reported): no two-view 3D for this pose
        return float("nan")
    est = np.array([x.points3d[ARM_JOINTS] for x in rows])
    truth = r.arms_world[[x.frame for x in rows]]
    if about_shoulder:
        est, truth = est - est[:, :, :1], truth - truth[:, :, :1]
    return float(np.nanmedian(np.linalg.norm(est[:, :, 1:] - truth[:, :, 1:], axis=-1))) / S.Body().arm_length * 100


def dtw_measures(est: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(both arms, per arm) DTW of (T, 2, 4) radian trajectories: Euclidean local cost summed
    along the warping path (eqs. 3.40-3.42) over the 8-vector of both arms, and over each arm's
    θ1-θ4 4-vector averaged over the two arms (the thesis plots and predicts per arm)."""
    per_arm = 0.5 * sum(dtw(est[:, s], truth[:, s]) for s in range(2))
    return dtw(est, truth), per_arm


def bench_table44(ssga: SSGAConfig, seeds: int) -> None:
    cams = cameras()
    kinds = ("without", "with", "two-view")
    dtws = {(k, m): [] for k in kinds for m in range(2)}
    fallbacks: list[str] = []
    for outliers in (0.0, 0.1, 0.2):
        level = {k: [] for k in kinds}
        for pose in POSES:
            angles, start = pose_angles(pose, lead_in=True)
            truth = angles[start:]
            for seed in range(seeds):
                r, stream = stream_of(angles, cams, 2.0, outliers, seed)
                cam = cams[0]
                raw = Case(pose, angles, start, r.keypoints[0], cam.to_camera(r.arms_world), cam, S.Body())
                level["without"].append(dtw_measures(run(raw, SSGA(ssga, seed=seed)).angles, truth))
                records = two_view(stream, None)
                fixed = corrected_case(pose, angles, start, r, records, cams)
                level["with"].append(dtw_measures(run(fixed, SSGA(ssga, seed=seed)).angles, truth))
                tv = [x for x in two_view(stream, ssga) if x.frame >= start]
                if any(x.angles is None for x in tv):  # not calibrated: Taiso uses one view
                    fallbacks.append(f"{pose} {outliers:.0%}")
                    level["two-view"].append(level["with"][-1])
                else:
                    level["two-view"].append(dtw_measures(np.nan_to_num(np.array([x.angles for x in tv])), truth))
        for k in kinds:
            for m in range(2):
                dtws[(k, m)].append(float(np.mean([v[m] for v in level[k]])))
    frames = ", ".join(f"{p} {len(load_template(p).angles)}" for p in POSES)
    names = ("both arms: 8-vector (θ1-θ4 left and right)", "per arm: θ1-θ4 4-vector, mean of the arms")
    for m, name in enumerate(names):
        rows = [
            ["thesis without correction", *THESIS_44["without"]],
            ["thesis with correction", *THESIS_44["with"]],
            ["ours without correction (1 view)", *dtws[("without", m)]],
            ["ours with correction (eqs. 4.7-4.10)", *dtws[("with", m)]],
            ["ours two-view (triangulation + SSGA on both)", *dtws[("two-view", m)]],
        ]
        print(f"\n## Table 4.4, DTW {name}: Euclidean cost in radians summed along the warping path over the "
              f"template frames ({frames}), σ = 2 px, mean of poses 1-3 x {seeds} seeds")  # fmt: skip
        print(table(rows, ["", "0 % outliers", "10 %", "20 %"]))
        w, tv = dtws[("with", m)], dtws[("two-view", m)]
        print(f"corrected 20 % / 0 %: {w[2] / w[0]:.2f} (target ≤ 1.5); two-view 20 % / 0 %: {tv[2] / tv[0]:.2f}")
    if fallbacks:
        print(
            "two-view could not calibrate (degenerate / unreliable, reported) and used the corrected"
            f" single view for: {', '.join(fallbacks)}"
        )


def bench_accuracy(ssga: SSGAConfig) -> None:
    cams = cameras()
    rows = []
    for noise, outliers in ((0.0, 0.0), (2.0, 0.2)):
        for pose in POSES:
            angles, start = pose_angles(pose, lead_in=True)
            r, stream = stream_of(angles, cams, noise, outliers, 0)
            records = two_view(stream, None)
            two, two_rel = arm_error_pct(records, r, start, False), arm_error_pct(records, r, start, True)
            cam = cams[0]
            raw = Case(pose, angles, start, r.keypoints[0], cam.to_camera(r.arms_world), cam, S.Body())
            e = errors(raw, run(raw, SSGA(ssga, seed=0)))
            mono = 0.5 * (e["elbow_med"] + e["wrist_med"])
            target = 2.0 if noise == 0 else 5.0
            rows.append([f"σ = {noise:.0f} px, {outliers:.0%} outliers", pose, two, two / target, two_rel, mono,
                         mono / two_rel])  # fmt: skip
    print("\n## 3D accuracy: median elbow/wrist error, % of arm length (nan: two-view not calibrated, reported)")
    print(
        table(
            rows,
            [
                "condition",
                "pose",
                "two-view (camera frame)",
                "/ target (2 %, 5 %)",
                "two-view (about shoulder)",
                "monocular SSGA (about shoulder)",
                "mono / two-view",
            ],
        )
    )


# --- 5b. More cameras ------------------------------------------------------------------------------
LAYOUT = ((15.0, 0.3), (-20.0, 0.1), (35.0, -0.2))  # cameras 2-4: yaw (°) and height offset (m)


def camera_rig(n: int) -> list[S.Camera]:
    out = [S.Camera()]
    for i, (yaw, dy) in enumerate(LAYOUT[: n - 1], start=1):
        side = S.second_view(yaw)
        out.append(S.Camera(id=f"cam{i}", rotation=side.rotation, translation=side.translation + [0, dy, 0]))
    return out


def bench_cameras(seeds: int) -> None:
    """3D error with 2, 3 and 4 cameras at σ = 2 px + 20 % outliers, self-calibrated and with the
    true calibration (the same person and keypoints of the first cameras each time)."""
    rows = []
    for pose in POSES:
        angles, start = pose_angles(pose, lead_in=True)
        for calibrated in (False, True):
            cells = []
            for n in (2, 3, 4):
                errs, used = [], []
                for seed in range(seeds):
                    cams = camera_rig(n)
                    r, stream = stream_of(angles, cams, 2.0, 0.2, seed)
                    calib = None
                    if calibrated:
                        calib = {c.id: Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation,
                                              t=c.translation) for c in cams}  # fmt: skip
                    cfg = MultiviewConfig(ssga=None, offset=0.0, body=S.Body().measures())
                    items = list(estimate_multiview(stream, cfg, calib))
                    records = [i for i in items if isinstance(i, MultiviewRecord)]
                    errs.append(arm_error_pct(records, r, start, False))
                    used.append(sum(getattr(i, "status", None) == "3d" for i in items))
                cells.append(f"{np.nanmedian(errs):.2f} ({np.median(used):.0f})")
            rows.append([pose, "calibration file" if calibrated else "self-calibrated", *cells])
    print(f"\n## 3D with more cameras: median elbow/wrist error, % of arm length, σ = 2 px, 20 % outliers "
          f"(median of {seeds} seeds; in brackets the cameras used for 3D)")  # fmt: skip
    print(table(rows, ["pose", "geometry", "2 cameras", "3 cameras", "4 cameras"]))


# --- 5c. Self-calibration against the true calibration (issue 16) -----------------------------------
HEIGHTS = (1.50, 1.62, 1.75, 1.88)  # m: several body sizes
SHARED_DATA = os.environ.get("TAISO_SHARED_DATA", os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data"))
REAL = os.path.join(SHARED_DATA, "pose2sim_multiperson")  # read there, never copied into the repo
REAL_CACHE = "/tmp/taiso-bench-selfcal"  # the detector's keypoints of the real clip (not in the repo)


def varied_body(height: float, rng: np.random.Generator) -> S.Body:
    """A body of `height` whose limbs differ from Drillis & Contini's proportions as people's do
    (σ 4 % per segment; measured forearms of older adults are 0.18-0.26 m)."""
    prior = BodyMeasures.from_height(height)
    u, f, w = 1 + 0.04 * rng.standard_normal(3)
    return S.Body(shoulder_width=prior.shoulder_width * w, upper_arm=prior.upper_arm * u, forearm=prior.forearm * f)


def _rescaled(points: np.ndarray, body: BodyMeasures) -> np.ndarray:
    """The subject's 3D (T, 17, 3) scaled by the limbs of `body`, as `limb_scale` scales the cameras."""
    limbs = np.array([body.upper_arm, body.upper_arm, body.forearm, body.forearm])
    return points * limb_scale(points, limbs)


def _quantiles(errors: list[float]) -> tuple[float, float, float]:
    e = np.asarray(errors)
    e = e[np.isfinite(e)]
    if not len(e):
        return np.nan, np.nan, np.nan
    return float(np.median(e)), float(np.percentile(e, 95)), float(e.max())


def _similarity_aligned(est: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(n, 3) `est` moved onto `truth` by the least-squares rotation, translation and scale
    (Umeyama): what remains is the reconstruction's shape error alone."""
    ok = np.isfinite(est).all(1) & np.isfinite(truth).all(1)
    a, b = est[ok] - est[ok].mean(0), truth[ok] - truth[ok].mean(0)
    U, d, Vt = np.linalg.svd(b.T @ a / len(a))
    sign = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    scale = float(np.trace(np.diag(d) @ sign)) / float((a**2).sum(1).mean())
    return (est - est[ok].mean(0)) @ (scale * U @ sign @ Vt).T + truth[ok].mean(0)


def _focals(items) -> tuple[list[float], list[float]]:
    """(the pairs' ESSAC focal lengths, the final ones after the joint refinement) of a run, in
    camera order."""
    pairs = [float(v) for i in items if getattr(i, "code", "") == "self_calibrated"
             for v in re.findall(r"f[12] = (\d+) px", i.message)]  # fmt: skip
    final = [float(v) for i in items if getattr(i, "code", "") == "cameras_refined"
             for v in re.findall(r"-> (\d+) px", i.message)]  # fmt: skip
    return pairs, final or pairs


# Phones' video: f / image diagonal 0.55-0.85 (docs/multiview.md, "A focal prior"); the truth of
# each camera of each run is drawn uniformly across it, not at the prior's centre (0.68).
PHONE_RANGE = (0.55, 0.85)
PHONE_DISTANCE = 3.0  # m: at 2 m a long phone focal length crops the T-pose's wrists


def _selfcal_run(angles, cams, body, seed: int, geometry: str, distance: float = PHONE_DISTANCE) -> tuple[list, dict]:
    """One run of the estimator on the rendered person (3 m in front of camera 0): `geometry`
    "self" (no intrinsics in the header: focal lengths, R and t estimated, with the default
    focal prior), "noprior" (the same, `focal_prior=None`), "focal" (the true focal lengths
    declared, R and t estimated) or "file" (the true calibration as a calibration file)."""
    r = S.render(angles, cams, body=body, noise_px=2.0, seed=seed, position=(0.0, 0.0, distance))
    header, lines = S.to_stream([r], cams)
    if geometry != "focal":
        header = header.model_copy(update={"cameras": [c.model_copy(update={"intrinsics": None})
                                                       for c in header.cameras]})  # fmt: skip
    calib = None
    if geometry == "file":
        calib = {c.id: Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams}
    cfg = MultiviewConfig(ssga=None, offset=0.0, body=body.measures())
    if geometry == "noprior":
        cfg.focal_prior = None
    items = list(estimate_multiview(Stream(header, lines, []), cfg, calib))
    recs = {x.frame: x for x in items if isinstance(x, MultiviewRecord) and x.points3d is not None}
    return items, recs


def _focal_errors(found: list[float], cams: list[S.Camera]) -> list[float]:
    """|f / f_true - 1| in % of each camera's estimate (camera order)."""
    return [abs(v / c.fx - 1) * 100 for v, c in zip(found, cams, strict=False)]


def _implausible(found: list[float], cams: list[S.Camera]) -> int:
    return sum(not is_plausible(v, c.width, c.height) for v, c in zip(found, cams, strict=False))


def bench_selfcal(seeds: int, ratios: tuple[float, float] | None = None, title: str = "",
                  distance: float = PHONE_DISTANCE) -> None:  # fmt: skip
    """Wrist error of self-calibrated two phones (focal lengths estimated, no intrinsics in the
    header) against DLT with the true calibration on the same keypoints, σ = 2 px, no outliers,
    side by side: without and with the focal prior, the true focal lengths declared (R, t
    self-calibrated: what the focal lengths cost), the true calibration through Taiso's pipeline
    (what correction and the track check add); and, with the prior, the geometry after a
    similarity or a scale alignment and the scale from the subject's height or the population's
    proportions (the same self-calibrated geometry rescaled as `limb_scale` does, see docs). Each
    camera's true f / diagonal is drawn uniformly in PHONE_RANGE per run, or `ratios` for all
    runs (a camera that is not a typical phone), the person `distance` m away. The clock offset
    is given and only the subject is seen, so no correspondence is wrong here."""
    names = ("true calibration (DLT)", "true calibration through the pipeline", "true focal lengths, R, t estimated",
             "self-calibrated, no prior, measured limbs", "self-calibrated, focal prior, measured limbs",
             "focal prior, height", "focal prior, proportions", "focal prior, scale aligned",
             "no prior, similarity aligned", "focal prior, similarity aligned")  # fmt: skip
    errors: dict[str, list[float]] = {name: [] for name in names}
    focal: dict[str, list[float]] = {f"{v}: {s}": [] for v in ("no prior", "prior") for s in ("pairs", "final")}
    implausible, runs, missing, per_run = 0, 0, 0, []
    wrists = ARM_JOINTS[:, 2]
    for pose in POSES:
        angles, start = pose_angles(pose, lead_in=True)
        for height in HEIGHTS:
            for _ in range(seeds):
                seed = runs  # one noise draw per run (the poses would share a seed's)
                rng = np.random.default_rng(seed + int(height * 100))
                body = varied_body(height, rng)
                drawn = tuple(float(v) for v in rng.uniform(*PHONE_RANGE, 2)) if ratios is None else ratios
                cams = S.phone_pair(drawn, 15.0, distance)
                true_rig = rig(cams)
                r = S.render(angles, cams, body=body, noise_px=2.0, seed=seed, position=(0.0, 0.0, distance))
                items, recs = _selfcal_run(angles, cams, body, seed, "self", distance)
                bare, plain = _selfcal_run(angles, cams, body, seed, "noprior", distance)
                _, filed = _selfcal_run(angles, cams, body, seed, "file", distance)
                _, declared = _selfcal_run(angles, cams, body, seed, "focal", distance)
                runs += 1
                for label, found in (("no prior", bare), ("prior", items)):
                    pairs, final = _focals(found)
                    focal[f"{label}: pairs"] += _focal_errors(pairs, cams)
                    focal[f"{label}: final"] += _focal_errors(final, cams)
                    implausible += _implausible(final, cams)
                codes = sorted({i.code for i in items if isinstance(i, MultiviewIssue)} - {"camera_status", "scale"})
                frames = [k for k in range(start, len(angles)) if k in recs and k in plain and k in filed
                          and k in declared]  # fmt: skip
                missing += len(angles) - start - len(frames)
                if not frames:
                    continue
                est = np.array([recs[k].points3d for k in frames])  # (T, 17, 3), camera 0 = world
                bare_est = np.array([plain[k].points3d for k in frames])
                truth = r.arms_world[frames][:, :, 2]  # (T, 2 sides, 3) wrists
                dlt = true_rig.triangulate(r.keypoints[0, frames, :, :2], r.keypoints[1, frames, :, :2])
                aligned = est[:, wrists]
                factor = np.nansum(aligned * truth) / np.nansum(aligned * aligned)  # least-squares scale

                def similar(points: np.ndarray, body=body, truth=truth) -> np.ndarray:
                    flat = _rescaled(points, body.measures())[:, wrists].reshape(-1, 3)
                    return _similarity_aligned(flat, truth.reshape(-1, 3)).reshape(truth.shape)

                estimates = {
                    "true calibration (DLT)": dlt[:, wrists],
                    "true calibration through the pipeline": np.array([filed[k].points3d for k in frames])[:, wrists],
                    "true focal lengths, R, t estimated": np.array([declared[k].points3d for k in frames])[:, wrists],
                    "self-calibrated, no prior, measured limbs": _rescaled(bare_est, body.measures())[:, wrists],
                    "self-calibrated, focal prior, measured limbs": _rescaled(est, body.measures())[:, wrists],
                    "focal prior, height": _rescaled(est, BodyMeasures.from_height(height))[:, wrists],
                    "focal prior, proportions": _rescaled(est, BodyMeasures.proportions())[:, wrists],
                    "focal prior, scale aligned": aligned * factor,
                    "no prior, similarity aligned": similar(bare_est),
                    "focal prior, similarity aligned": similar(est),
                }
                for name, points in estimates.items():
                    errors[name] += list(np.linalg.norm(points - truth, axis=-1).ravel())
                run_error = [np.nanmedian(np.linalg.norm(estimates[names[i]] - truth, axis=-1)) for i in (3, 4)]
                per_run.append((float(run_error[1]), float(run_error[0]), pose, height, seed, drawn,
                                " / ".join(f"{v:.0f}" for v in _focals(items)[1]), codes))  # fmt: skip
    base = _quantiles(errors["true calibration (DLT)"])
    rows = []
    for name, e in errors.items():
        q = _quantiles(e)
        ratio = " / ".join(f"{v / b:.2f}" for v, b in zip(q, base, strict=True))
        rows.append([name, q[0] * 100, q[1] * 100, q[2] * 100, ratio])
    lo, hi = ratios or PHONE_RANGE
    truths = (
        f"f / diagonal {lo:.2f} and {hi:.2f}"
        if ratios
        else f"f / diagonal drawn in {lo:.2f}-{hi:.2f} per camera and run"
    )
    print(f"\n## Self-calibration vs the true calibration{title}: wrist error, cm (two portrait {S.PHONE_SIZE[0]}x"
          f"{S.PHONE_SIZE[1]} phones 15° apart, {truths}, person at {distance:g} m, σ = 2 px, no outliers, "
          f"poses 1-3 after a T-pose, heights {HEIGHTS} m with ±4 % limbs, {seeds} seeds: {runs} runs, every "
          f"wrist of every frame; frames without 3D in any row: {missing})")  # fmt: skip
    print(table(rows, ["geometry, scale", "median", "p95", "worst", "ratio to DLT median / p95 / worst"]))
    for label, fe in focal.items():
        fe = np.array(fe)
        if len(fe):
            print(f"focal lengths, {label}: {len(fe)} estimates, error median {np.median(fe):.1f} %, "
                  f"p95 {np.percentile(fe, 95):.1f} %, worst {fe.max():.1f} %")  # fmt: skip
    print(f"final focal lengths outside the plausible range (both variants): {implausible}")
    print("worst runs (median wrist error cm, prior / no prior; pose, height, seed, true f/diag, final f px, issues):")
    for err, bare_err, pose, height, seed, drawn, f, codes in sorted(per_run, reverse=True)[:6]:
        print(f"  {err * 100:6.1f} / {bare_err * 100:6.1f}  {pose} {height:.2f} m seed {seed}: "
              f"{drawn[0]:.2f} / {drawn[1]:.2f}; f {f or '-'}; {', '.join(codes)}")  # fmt: skip


def _truth_refined(cams: list[S.Camera], r, window: list[int], frames: list[int],
                   body: S.Body) -> tuple[list[float], np.ndarray]:  # fmt: skip
    """The joint refinement (`views.refine`, both focal lengths free, no prior) started at the
    true cameras on the true correspondences, then scaled by the measured limbs: its focal errors
    (%) and the (T, 2, 3) wrists of `frames`. What the images at this σ hold about the focal
    lengths for this cost, whatever ESSAC's start."""
    from server.estimation.multiview.views import ViewSet
    from server.estimation.multiview.views import refine as refine_views

    g = rig(cams)
    rows = np.array(window)[np.linspace(0, len(window) - 1, min(len(window), 150)).astype(int)]
    out = refine_views(ViewSet((g.K1, g.K2), (np.eye(3), g.R), (np.zeros(3), g.t)), r.keypoints[:, rows, :, :2],
                       [1], ARM_BONES, free_focals=(0, 1), max_evaluations=60)  # fmt: skip
    points = out.triangulate(r.keypoints[:, frames, :, :2])
    wrists = _rescaled(points, body.measures())[:, ARM_JOINTS[:, 2]]
    return [abs(K[0, 0] / c.fx - 1) * 100 for K, c in zip(out.K, cams, strict=True)], wrists


def bench_yaws(seeds: int, yaws: list[float]) -> None:
    """The self-calibration protocol above (phones drawn across PHONE_RANGE, measured limbs,
    σ = 2 px, no intrinsics declared) for a second camera turned `yaws` degrees about the person
    (0.3 m lower): without and with the focal prior, against DLT with the true calibration; beside
    them the joint refinement started at the true cameras (no prior: the focal lengths its cost
    holds whatever ESSAC's start) and the true focal lengths declared (R, t self-calibrated).
    Fewer runs than the section above (heights 1.50 and 1.88 m)."""
    rows, focal_rows = [], []
    wrists = ARM_JOINTS[:, 2]
    for yaw in yaws:
        dlt_e, self_e, bare_e, data_e, known_e = [], [], [], [], []
        final_f, bare_f, pair_f, bare_pair_f, data_f = [], [], [], [], []
        implausible, runs, lost = 0, 0, 0
        for pose in POSES:
            angles, start = pose_angles(pose, lead_in=True)
            for height in (HEIGHTS[0], HEIGHTS[-1]):
                for _ in range(seeds):
                    seed = runs  # one noise draw per run (the poses would share a seed's)
                    rng = np.random.default_rng(seed + int(height * 100))
                    body = varied_body(height, rng)
                    cams = S.phone_pair(tuple(float(v) for v in rng.uniform(*PHONE_RANGE, 2)), yaw, PHONE_DISTANCE)
                    true_rig = rig(cams)
                    r = S.render(angles, cams, body=body, noise_px=2.0, seed=seed, position=(0.0, 0.0, PHONE_DISTANCE))
                    items, recs = _selfcal_run(angles, cams, body, seed, "self")
                    bare, plain = _selfcal_run(angles, cams, body, seed, "noprior")
                    _, declared = _selfcal_run(angles, cams, body, seed, "focal")
                    runs += 1
                    for found, pf, ff in ((items, pair_f, final_f), (bare, bare_pair_f, bare_f)):
                        pairs, final = _focals(found)
                        pf += _focal_errors(pairs, cams)
                        ff += _focal_errors(final, cams)
                        implausible += _implausible(final, cams)
                    every = list(range(start, len(angles)))
                    errs, best = _truth_refined(cams, r, list(range(len(angles))), every, body)
                    data_f += errs
                    data_e += list(np.linalg.norm(best - r.arms_world[every][:, :, 2], axis=-1).ravel())
                    dlt = true_rig.triangulate(r.keypoints[0, every, :, :2], r.keypoints[1, every, :, :2])
                    dlt_e += list(np.linalg.norm(dlt[:, wrists] - r.arms_world[every][:, :, 2], axis=-1).ravel())
                    for found_recs, out in ((recs, self_e), (plain, bare_e)):
                        frames = [k for k in every if k in found_recs]
                        if out is self_e:
                            lost += len(every) - len(frames)
                        if frames:
                            est = _rescaled(np.array([found_recs[k].points3d for k in frames]), body.measures())
                            out += list(np.linalg.norm(est[:, wrists] - r.arms_world[frames][:, :, 2], axis=-1).ravel())
                    known = [k for k in every if k in declared]
                    if known:
                        est = np.array([declared[k].points3d for k in known])[:, wrists]
                        known_e += list(np.linalg.norm(est - r.arms_world[known][:, :, 2], axis=-1).ravel())
        base = _quantiles(dlt_e)
        ratios = [" / ".join(f"{o / b:.2f}" for o, b in zip(_quantiles(e), base, strict=True))
                  for e in (bare_e, self_e, data_e, known_e)]  # fmt: skip
        rows.append([f"{yaw:.0f}°", " / ".join(f"{v * 100:.2f}" for v in base),
                     " / ".join(f"{v * 100:.2f}" for v in _quantiles(self_e)), *ratios, f"{lost}"])  # fmt: skip
        cells = [_quantiles(f) for f in (bare_pair_f, bare_f, pair_f, final_f, data_f)]
        focal_rows.append([f"{yaw:.0f}°", *(" / ".join(f"{v:.1f}" for v in c) for c in cells), implausible])
    print(f"\n## Self-calibration against the second camera's yaw: wrist error, cm (phones' f / diagonal drawn in "
          f"{PHONE_RANGE[0]}-{PHONE_RANGE[1]}, person at {PHONE_DISTANCE:g} m, measured limbs, σ = 2 px, "
          f"poses 1-3 after a T-pose, heights {HEIGHTS[0]} and {HEIGHTS[-1]} m ±4 % limbs, {seeds} seeds each, "
          f"seeds 0-{runs - 1}: {runs} runs per yaw; median / p95 / worst; frames without 3D apart)")  # fmt: skip
    print(table(rows, ["yaw", "DLT, true calibration", "focal prior", "ratio: no prior", "ratio: focal prior",
                       "refinement started at the truth: ratio", "true focal lengths declared: ratio",
                       "frames without 3D (prior)"]))  # fmt: skip
    print("focal length error % (median / p95 / worst against each camera's truth)")
    print(table(focal_rows, ["yaw", "no prior: pairs' ESSAC", "no prior: final", "prior: pairs' ESSAC",
                             "prior: final", "refinement started at the truth",
                             "final outside the plausible range"]))  # fmt: skip


def real_streams() -> tuple[Stream, list]:
    """The real four-camera clip: each video through `Detector` (cached under REAL_CACHE), the
    per-camera streams combined into one multi-camera stream (what multi-video `taiso detect` will do)."""
    from server.estimation.detector import Detector
    from server.estimation.importers.calibration_toml import read_calibration
    from server.protocol.stream import CameraInfo, FrameLine, PersonKeypoints, StreamHeader, read_stream, write_stream

    calib = read_calibration(os.path.join(REAL, "calibration", "Calib.toml"))
    os.makedirs(REAL_CACHE, exist_ok=True)
    cams, lines = [], []
    for index, cam in enumerate(calib, start=1):
        path = os.path.join(REAL_CACHE, f"{cam.name}.jsonl")
        if not os.path.exists(path):
            cap = cv2.VideoCapture(os.path.join(REAL, "videos", f"cam0{index}.mp4"))
            fps = cap.get(cv2.CAP_PROP_FPS)
            detector, frames, n = Detector(), [], 0
            while True:
                ok, image = cap.read()
                if not ok:
                    break
                people = [PersonKeypoints(id=p.id, keypoints=p.keypoints.round(2).tolist())
                          for p in detector.detect(image)]  # fmt: skip
                frames.append(FrameLine(camera=cam.name, t=n / fps, frame=n, people=people))
                n += 1
            info = [CameraInfo(id=cam.name, width=cam.camera.width, height=cam.camera.height)]
            write_stream(path, StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=fps, cameras=info,
                                            meta={}), frames)  # fmt: skip
        one = read_stream(path)
        cams += one.header.cameras
        lines += one.frames
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=60.0, cameras=cams, meta={})
    return Stream(header, sorted(lines, key=lambda f: (f.t, f.camera)), []), calib


def _subject_limbs(items, person: int) -> np.ndarray:
    points = np.array([x.points3d for x in items if isinstance(x, MultiviewRecord) and x.person == person
                       and x.points3d is not None])  # fmt: skip
    return np.nanmedian(bone_lengths(points, ARM_BONES), axis=0) if len(points) else np.full(4, np.nan)


def bench_real() -> None:
    """Self-calibration of the real four cameras against their Calib.toml, without and with the
    focal prior (one process): each camera's focal length (the pairs' ESSAC, then the joint
    refinement's) and its error, its status, the subject's limbs and wrists against their
    triangulation with Calib.toml. Older figures (every person in ESSAC, fixed limbs, no focal
    check) are in docs/multiview.md."""
    from server.estimation.importers.calibration_toml import cameras_by_id

    stream, calib = real_streams()
    truth = {c.name: float(c.camera.K[0, 0]) for c in calib}
    diagonal = {c.id: float(np.hypot(c.width, c.height)) for c in stream.header.cameras}
    ref = stream.header.cameras[0].id
    files = cameras_by_id([c.id for c in stream.header.cameras], calib)
    filed = list(estimate_multiview(stream, MultiviewConfig(ssga=None), files))
    print(
        "\n## Real four-camera clip (Pose2Sim two-person demo, 100 frames at 60 fps): self-calibrated focal "
        "lengths against Calib.toml (f / diagonal: "
        + ", ".join(f"{k} {v / diagonal[k]:.3f}" for k, v in truth.items())
        + ")"
    )
    for label, prior in (("no prior", None), ("focal prior", MultiviewConfig().focal_prior)):
        items = list(estimate_multiview(stream, MultiviewConfig(ssga=None, focal_prior=prior)))
        pairs, final, status = {}, {}, {}
        for i in items:
            if isinstance(i, MultiviewIssue) and i.code == "self_calibrated":
                f1, f2 = (float(v) for v in re.findall(r"f[12] = (\d+) px", i.message))
                pairs.setdefault(ref, f1)
                pairs[i.camera] = f2
            if isinstance(i, MultiviewIssue) and i.code == "cameras_refined":
                final.update({cam: float(f) for cam, f in re.findall(r"(\S+) \d+ -> (\d+) px", i.message)})
            if isinstance(i, MultiviewIssue) and i.code in ("focal_implausible", "cameras_refined"):
                print(f"  {label}: {i.code}: {i.message}")
            if isinstance(i, MultiviewIssue) and i.code == "camera_status":
                status[i.camera] = i.status
        rows = []
        for cam, f in pairs.items():
            end = final.get(cam, f)
            rows.append([cam, truth[cam], f, f"{(f / truth[cam] - 1) * 100:+.1f}", end,
                         f"{(end / truth[cam] - 1) * 100:+.1f}", status.get(cam, "")])  # fmt: skip
        print(f"### {label}")
        print(table(rows, ["camera", "Calib.toml px", "pairs' ESSAC px", "error %", "final px", "error %", "status"]))
        subject = next((int(m.group(1)) for i in items if getattr(i, "code", "") == "subject"
                        for m in [re.search(r"person (\d+)", i.message)] if m), 0)  # fmt: skip
        print(
            f"subject (person {subject}) upper arm L/R, forearm L/R (m): self-calibrated "
            + " / ".join(f"{v:.3f}" for v in _subject_limbs(items, subject))
            + "; with Calib.toml "
            + " / ".join(f"{v:.3f}" for v in _subject_limbs(filed, subject))
        )

        # The subject's wrists, self-calibrated against triangulated with Calib.toml (both in the
        # reference camera's frame, metres): the real clip's counterpart of the synthetic ratio.
        def wrists(found: list, subject: int = subject) -> dict:
            return {r.frame: r.points3d[ARM_JOINTS[:, 2]] for r in found if isinstance(r, MultiviewRecord)
                    and r.person == subject and r.points3d is not None}  # fmt: skip

        mine, ref3d = wrists(items), wrists(filed)
        d = np.array([np.linalg.norm(mine[k] - ref3d[k], axis=-1) for k in sorted(mine.keys() & ref3d.keys())])
        d = d.ravel()[np.isfinite(d.ravel())] * 100
        if d.size:
            print(f"subject's wrists, self-calibrated against Calib.toml's 3D: {d.size} wrist-frames, median "
                  f"{np.median(d):.1f} cm, p95 {np.percentile(d, 95):.1f} cm, worst {d.max():.1f} cm")  # fmt: skip


def _flexion(items: list, person: int) -> dict[tuple[int, int], float]:
    """(frame, side) -> the person's elbow flexion (deg) from their 3D: an angle, scale-free."""
    out = {}
    for r in items:
        if isinstance(r, MultiviewRecord) and r.person == person and r.points3d is not None:
            for side, (s, e, w) in enumerate(ARM_JOINTS):
                upper, fore = r.points3d[e] - r.points3d[s], r.points3d[w] - r.points3d[e]
                if np.isfinite(upper).all() and np.isfinite(fore).all():
                    c = upper @ fore / (np.linalg.norm(upper) * np.linalg.norm(fore))
                    out[r.frame, side] = float(np.degrees(np.arccos(np.clip(c, -1, 1))))
    return out


def detected_stream() -> Stream:
    """The four videos through `taiso detect` itself (cached under REAL_CACHE), as a user runs it."""
    from server.cli import main as taiso
    from server.protocol.stream import read_stream

    path = os.path.join(REAL_CACHE, "taiso-detect.jsonl")
    if not os.path.exists(path):
        os.makedirs(REAL_CACHE, exist_ok=True)
        videos = [os.path.join(REAL, "videos", f"cam0{i}.mp4") for i in range(1, 5)]
        if taiso(["detect", *videos, "-o", path]) != 0:
            raise SystemExit("taiso detect failed on the real clip")
    return read_stream(path)


def bench_pairs() -> None:
    """The real clip's cameras in twos, as a centre's two phones with no calibration file (the
    keypoints of `taiso detect`): each pair self-calibrated with the default (focal prior, a
    typical phone's focal length as the last resort) and with the images alone, against the same
    pair with Calib.toml: the second camera's status and the subject's elbow flexion from the 3D
    (angles need no metric scale). Self-calibration is sensitive to the keypoints: on
    `real_streams`' (another rounding) the pairs come out otherwise."""
    from server.estimation.importers.calibration_toml import cameras_by_id, read_calibration

    stream = detected_stream()
    calib = read_calibration(os.path.join(REAL, "calibration", "Calib.toml"))
    names = [c.id for c in stream.header.cameras]
    rows = []
    for pair in ((0, 1), (0, 3), (1, 3), (0, 2)):
        ids = [names[i] for i in pair]
        header = stream.header.model_copy(update={"cameras": [c for c in stream.header.cameras if c.id in ids]})
        two = Stream(header, [f for f in stream.frames if f.camera in ids], [])
        filed = _flexion(list(estimate_multiview(two, MultiviewConfig(ssga=None), cameras_by_id(ids, calib))), 0)
        for label, prior in (("default", MultiviewConfig().focal_prior), ("images alone", None)):
            items = list(estimate_multiview(two, MultiviewConfig(ssga=None, focal_prior=prior)))
            codes = {i.code for i in items if isinstance(i, MultiviewIssue)}
            status = next(i.status for i in items if isinstance(i, MultiviewIssue) and i.code == "camera_status"
                          and i.camera == ids[1])  # fmt: skip
            mine = _flexion(items, 0)
            d = np.array([abs(mine[k] - filed[k]) for k in mine.keys() & filed.keys()])
            figures = [float(d.mean()), float(np.median(d)), float(np.percentile(d, 95))] if d.size else ["-"] * 3
            rows.append([" + ".join(ids), len(filed), label, status, "focal_assumed" in codes, len(d), *figures])
    print("\n## Real clip, cameras in twos without calibration: the subject's elbow flexion from the 3D against "
          "the same pair with Calib.toml (deg)")  # fmt: skip
    print(table(rows, ["cameras", "arm-frames with Calib.toml", "self-calibration", "second camera",
                       "typical phone focal used",
                       "arm-frames", "mean", "median", "p95"]))  # fmt: skip


# --- 6. Clock alignment ---------------------------------------------------------------------------
def bench_offset(seeds: int) -> None:
    rows = []
    cams = cameras()
    for pose in POSES:
        for noise in (0.0, 2.0):
            errs = []
            for seed in range(seeds):
                angles, _ = pose_angles(pose, lead_in=False)
                _, stream = stream_of(angles, cams, noise, 0.1, seed)
                tr = camera_tracks(stream)
                a, b = tr["cam0"], tr["cam1"]
                rng = np.random.default_rng(seed)
                keep = rng.random(len(b.times)) > 0.2
                jitter = rng.uniform(-0.003, 0.003, keep.sum())
                b = CameraTrack(b.camera, b.times[keep] + 0.137 + jitter, b.frames[keep], b.keypoints[keep])
                delta, _ = estimate_offset(a, b)
                errs.append(abs(delta - 0.137) * 1000)
            rows.append([pose, f"{noise:.0f}", float(np.median(errs)), float(np.max(errs))])
    print("\n## Clock offset (true +137 ms; camera 1 drops 20 % of frames, ±3 ms stamp jitter, 10 % outliers)")
    print(table(rows, ["pose", "σ px", "median |error| ms", "max |error| ms"]) + "  (one frame = 33 ms)")


# --- 7. Speed --------------------------------------------------------------------------------------
def bench_speed(times: dict[str, float]) -> None:
    cams = cameras()
    geometry = rig(cams)
    F = _fundamental(geometry)
    angles, _ = pose_angles("pose3", lead_in=False)
    people = [
        S.render(
            angles, cams, position=(0.45 * i - 1.6, 0.0, 2.5 + 0.2 * (i % 2)), noise_px=2.0, outlier_rate=0.1, seed=i
        )
        for i in range(8)
    ]
    p1 = np.stack([p.keypoints[0, ..., :2] for p in people], axis=1)  # (T, 8, 17, 2)
    p2 = np.stack([p.keypoints[1, ..., :2] for p in people], axis=1)
    t_count = len(p1)
    t0 = time.perf_counter()
    fixed = correct(F, p1, p2, tau=6.0)
    t_corr = (time.perf_counter() - t0) / t_count * 1000
    t0 = time.perf_counter()
    triangulate(geometry.P1, geometry.P2, fixed.p1, fixed.p2)
    t_tri = (time.perf_counter() - t0) / t_count * 1000
    t0 = time.perf_counter()
    for k in range(t_count):
        a, b = fixed.p1[k].reshape(-1, 2).T, fixed.p2[k].reshape(-1, 2).T
        cv2.triangulatePoints(geometry.P1, geometry.P2, np.nan_to_num(a), np.nan_to_num(b))
    t_cv = (time.perf_counter() - t0) / t_count * 1000
    rows = [
        ["correction (eqs. 4.7-4.10), 8 people x 17 joints", t_corr, ""],
        ["triangulation (ours, batched DLT)", t_tri, f"OpenCV triangulatePoints per frame: {t_cv:.3f} ms"],
        ["correction + triangulation", t_corr + t_tri, f"budget at 30 fps: 33 ms ({(t_corr + t_tri) / 33.3:.1%})"],
        [
            "F refit: ESSAC (F only), 40 new frames",
            times["ESSAC refit"],
            f"OpenCV USAC_MAGSAC: {times['MAGSAC refit']:.1f} ms (ESSAC / MAGSAC = {times['ratio cold']:.1f})",
        ],
        [
            "F refit: ESSAC (F only) seeded by the previous F",
            times["ESSAC seeded"],
            f"ESSAC / MAGSAC = {times['ratio seeded']:.1f}",
        ],
        [
            "self-calibration: ESSAC with focal lengths",
            times["ESSAC (F + focal lengths)"],
            f"OpenCV FM_RANSAC: {times['OpenCV FM_RANSAC']:.1f} ms",
        ],
    ]
    print("\n## Speed (ms; per frame unless a refit)")
    print(table(rows, ["step", "ms", "baseline"]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds, smaller SSGA budget")
    parser.add_argument(
        "--sections",
        default="frames,focal,offset,table44,accuracy,cameras,selfcal,nonphone,yaws,real,pairs",
        help="comma-separated optional sections (F and speed always run)",
    )
    parser.add_argument("--yaws", default="15,30,45,60,90", help="second camera's yaws (°) of the yaws section")
    args = parser.parse_args()
    seeds = 3 if args.quick else 9
    ssga = SSGAConfig(agents=100, iterations=300) if args.quick else SSGAConfig()
    sections = set(args.sections.split(","))
    times = bench_f(seeds)
    if "frames" in sections:
        bench_frames(seeds)
    if "focal" in sections:
        bench_focal(seeds)
    if "offset" in sections:
        bench_offset(seeds)
    bench_speed(times)
    if "table44" in sections:
        bench_table44(ssga, 1 if args.quick else 2)
    if "accuracy" in sections:
        bench_accuracy(ssga)
    if "cameras" in sections:
        bench_cameras(seeds)
    if "selfcal" in sections:
        bench_selfcal(2 if args.quick else 3)
    if "nonphone" in sections:  # cameras that are not typical phones: does the evidence override the prior?
        bench_selfcal(1, (0.68, 1.2), ", a zoomed camera 1 (5 m away: at 3 m it crops the person)", 5.0)
        bench_selfcal(1, (0.42, 0.42), ", two wide cameras (the thesis rig's 0.42)")
    if "yaws" in sections:
        bench_yaws(1 if args.quick else 2, [float(v) for v in args.yaws.split(",")])
    if "real" in sections:
        bench_real()
    if "pairs" in sections:
        bench_pairs()


if __name__ == "__main__":
    main()
