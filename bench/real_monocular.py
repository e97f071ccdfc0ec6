"""One camera, real people: `taiso detect` + one-camera `taiso estimate` of each of the four
pose2sim cameras, scored against the four-camera triangulation with the file calibration.

Reference: both people triangulated (DLT, server.estimation.multiview.triangulation) from all four
cameras' detections (Taiso's detector, full model, points undistorted with the file's K and
distortion). Left/right labels are made to agree per joint pair (each view's labelling of the
pair chosen to fit the other views best, and of that and its mirror image the one nearer the
pair's last position: a person's sides do not jump; a whole-body choice anchored on one camera
mirrored the reference in single frames where that camera swapped). A joint needs >= 3 views;
the view farthest from the others (> 15 px reprojection) is dropped while 3 remain, and a joint
still > 40 px from a view is unknown (the views disagree) rather than wrong. The reference is
built from the same detector's keypoints, so it shares its biases but not its depth guesses.
People are matched across cameras by their track ids (the majority of per-frame epipolar
assignments to the camera that sees both people most often).

Scored per camera on every frame where the estimator gave angles (`status: tracking`), in that
camera's frame:
- elbow and wrist position about the shoulder, as % of the person's arm length (reference upper arm
  + forearm, median over frames); the estimate's joints3d (pixels at the shoulders' depth) are
  turned into metres with the reference shoulder depth and the file focal length;
- elbow flexion (angle between upper arm and forearm) and upper-arm elevation (angle between the
  upper arm and the reference trunk's downward axis, used for every method) MAE in degrees;
- each against two baselines on the same frames: "flat" (every joint at the shoulder's depth: the
  2D keypoints lifted to z = 0) and BlazePose's own world landmarks (the stream's `world`);
- coverage: share of the frames where the camera saw the person (confirmed track) that got
  angles, and the time from the first such frame to the first angles;
- the same angles split by the records' `facing_away` flag (the person's back to the camera).
When the estimator gives no angles at all (e.g. it waits for a T-pose nobody holds), the baselines
are scored on every visible frame and the estimator's row says so.

--breakdown decomposes the error: the same estimator fed the reference projected into the camera
(perfect 2D: what is left is the lifting error), the detections' 2D error against that projection
(an arm whose mirror-image labels fit better counts as swapped), per camera, person and frame
category (labels swapped, 2D off by > 20 % of the arm, arm by the side < 30 deg, raised > 90 deg,
in between), and the worst frames.

--intrinsics adds the estimator given the file's intrinsics (a phone's stream declares none, so
`taiso estimate` assumes a typical phone's focal length), with real and, under --breakdown, perfect 2D.

--recording singleperson scores Pose2Sim's single-person demo instead (a second real recording
by the same four cameras, fetched once from PyPI: bench/pose2sim_demo.py).

Usage: [TAISO_SHARED_DATA=.../shared/data] .venv/bin/python bench/real_monocular.py [--breakdown] [--seed N]
    [--sweep [B,F,W ...]]  (the depth priors' weights jointly, on the same detections) [--intrinsics]
    [--recording multiperson|singleperson]
"""

from __future__ import annotations

import argparse
import collections
import itertools
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from common import prior_sweep, table
from detector_real import (
    CAMERAS,
    COCO_MIRROR,
    MULTI,
    calibration,
    fundamental,
    match,
    read,
    undistort,
)
from pose2sim_demo import single_person

from server.estimation.detector import Detector
from server.estimation.multiview.triangulation import triangulate_views
from server.estimation.optimisers import SSGAConfig
from server.estimation.stream_estimation import EstimationOptions, estimate_lines
from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    Intrinsics,
    PersonKeypoints,
    StreamHeader,
)

FPS = 60.0
FIRST = "taiso estimate"  # the estimator as shipped: the row the coverage and the facing split are of
FACING = {"facing the camera or side-on": False, "facing_away": True}
BASELINES = ("flat lift", "blazepose world")
SEED = 0  # the estimator's (--seed)
SIZES: dict[str, tuple[int, int]] = {}  # camera -> (height, width) of its video
MIN_CONF = 0.5
# The estimator as `taiso estimate` runs it, and without the pose model's depth prior or its trunk
# frame (the arm model in the camera's axes instead of the person's), or without the facing guard
# (the pose model's front/back flips kept as it gives them: server/estimation/facing.py; ablation).
VARIANTS = {
    "taiso estimate": EstimationOptions(),
    "  without pose-model depth": EstimationOptions(ssga=SSGAConfig(prior_world=0.0)),
    "  without the pose model's trunk frame": EstimationOptions(trunk_frame=False),
    "  without the centred average (--smooth 0)": EstimationOptions(smooth=0.0),
    "  with length tolerance 0.1": EstimationOptions(ssga=SSGAConfig(length_tolerance=0.1)),
    "  without the facing guard": EstimationOptions(facing_guard=False),
}
PERSPECTIVE = "  given the file's intrinsics"  # --intrinsics: this row gets the file's K
REPROJ_PX = 15.0
UNKNOWN_PX = 40.0  # ~8 cm at the people's 2-4 m: the views disagree, the joint is unknown
RECENT = 10  # frames (1/6 s) a joint's last position stays the reference for its label
ARM = {"left": (5, 7, 9), "right": (6, 8, 10)}
NAMES = {5: "left_shoulder", 7: "left_elbow", 9: "left_wrist",
         6: "right_shoulder", 8: "right_elbow", 10: "right_wrist"}  # fmt: skip


def detect(frames: list[np.ndarray]) -> list[list]:
    det = Detector(threads=1)
    return [det.detect(f) for f in frames]


def identities(found: dict[str, list[list]], cams: dict) -> dict[str, dict[int, int]]:
    """camera -> {track id: global person id (the reference camera's track id)}."""
    ref = max(found, key=lambda c: sum(len(f) >= 2 for f in found[c]))
    out = {ref: {p.id: p.id for f in found[ref] for p in f}}
    for c in found:
        if c == ref:
            continue
        F = fundamental(cams[ref], cams[c])
        votes: dict[int, collections.Counter] = collections.defaultdict(collections.Counter)
        for fr, fc in zip(found[ref], found[c], strict=False):
            a = [undistort(p.keypoints, cams[ref]) for p in fr]
            b = [undistort(p.keypoints, cams[c]) for p in fc]
            for i, j, _ in match(F, a, b):
                votes[fc[j].id][fr[i].id] += 1
        out[c] = {tid: v.most_common(1)[0][0] for tid, v in votes.items()}
    return out


def _reprojection(Pv: np.ndarray, X: np.ndarray, x: np.ndarray) -> np.ndarray:
    proj = np.einsum("vij,nj->vni", Pv, np.column_stack([X, np.ones(len(X))]))
    return np.linalg.norm(proj[..., :2] / proj[..., 2:] - x, axis=-1)  # (V, 17), NaN where unseen


PAIRS = [(i, int(COCO_MIRROR[i])) for i in range(1, 17, 2)]  # left/right joint pairs of COCO-17


def _relabel(x: np.ndarray, pair: tuple[int, int], flips) -> np.ndarray:
    """x (views, 2, 2) of one pair with the views in `flips` exchanged."""
    out = x[:, list(pair)].copy()
    out[np.asarray(flips, bool)] = out[np.asarray(flips, bool)][:, ::-1]
    return out


def reference(found, ids, cams, cameras: tuple[str, ...] = CAMERAS) -> dict[int, np.ndarray]:
    """global person -> (frames, 17, 3) joints triangulated from `cameras` (world frame), NaN where unknown.
    For each left/right joint pair, the views' labels are made to agree (the relabelling of the
    views of least median reprojection error); of that relabelling and its mirror image, the one
    nearer the pair's last position (within RECENT frames) is kept: a person's sides do not jump;
    without one, the one that relabels fewer views. A joint is unknown where it stays more than REPROJ_PX from
    a view after the farthest views were dropped (3 views kept)."""
    frames = min(len(v) for v in found.values())
    P = {c: cams[c]["K"] @ np.hstack([cams[c]["R"], cams[c]["t"][:, None]]) for c in cameras}
    Pv = np.array([P[c] for c in cameras])
    people = sorted({g for m in ids.values() for g in m.values()})
    out = {g: np.full((frames, 17, 3), np.nan) for g in people}
    for g in people:
        previous, when = np.full((17, 3), np.nan), np.full(17, -RECENT - 1)
        for f in range(frames):
            x = np.full((len(cameras), 17, 2), np.nan)
            for v, c in enumerate(cameras):
                for p in found[c][f]:
                    if ids[c].get(p.id) == g:
                        kp = undistort(p.keypoints, cams[c])
                        x[v] = np.where(kp[:, 2:3] >= MIN_CONF, kp[:, :2], np.nan)
            for pair in PAIRS:
                seen = np.isfinite(x[:, list(pair)]).all(-1).any(-1)
                best = None
                for rel in itertools.product((False, True), repeat=len(cameras) - 1):
                    xp = _relabel(x, pair, (False, *rel))
                    err = _reprojection(Pv, triangulate_views(Pv, xp), xp)
                    med = np.nanmedian(err) if np.isfinite(err).any() else np.inf
                    if best is None or med < best[0]:
                        best = (med, np.array((False, *rel)))
                options = []
                for flips in (best[1], ~best[1]):
                    xp = _relabel(x, pair, flips)
                    last = np.where((f - when[list(pair)] <= RECENT)[:, None], previous[list(pair)], np.nan)
                    d = np.linalg.norm(triangulate_views(Pv, xp) - last, axis=-1)
                    jump = np.nanmean(d) if np.isfinite(d).any() else np.inf
                    options.append((jump, int((flips & seen).sum()), xp))
                x[:, list(pair)] = min(options, key=lambda o: o[:2])[2]
            X = triangulate_views(Pv, x)
            for _ in range(len(cameras) - 3):  # drop the worst view of a joint while 3 remain
                err = np.nan_to_num(_reprojection(Pv, X, x), nan=-1.0)
                worst = err.argmax(0)
                bad = (err.max(0) > REPROJ_PX) & (np.isfinite(x).all(-1).sum(0) > 3)
                if not bad.any():
                    break
                x[worst[bad], np.flatnonzero(bad)] = np.nan
                X = triangulate_views(Pv, x)
            far = np.nan_to_num(_reprojection(Pv, X, x), nan=0.0).max(0) > UNKNOWN_PX
            X[(np.isfinite(x).all(-1).sum(0) < 3) | far] = np.nan
            out[g][f] = X
            known = np.isfinite(X).all(-1)
            previous[known], when[known] = X[known], f
    return out


def estimate(found: list[list], camera: str, options: EstimationOptions | None = None,
             K: np.ndarray | None = None) -> tuple[dict, float, set]:  # fmt: skip
    """(track id, frame) -> {joint index: xyz} of `tracking` records, seconds spent, and the
    (track id, frame) of records flagged `facing_away`; K: the camera's intrinsics declared in
    the stream (perspective), None: none (as a phone's stream)."""
    h, w = SIZES.get(camera, (1920, 1088))
    intr = None if K is None else Intrinsics(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2])
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=FPS,
                          cameras=[CameraInfo(id=camera, width=w, height=h, intrinsics=intr)])  # fmt: skip
    lines = (FrameLine(camera=camera, t=i / FPS, frame=i, people=[p.to_protocol() for p in people])
             for i, people in enumerate(found))  # fmt: skip
    out, away = {}, set()
    start = time.process_time()
    for rec in estimate_lines(header, lines, replace(options or EstimationOptions(), seed=SEED)):
        if isinstance(rec, dict) and rec.get("status") == "tracking" and rec.get("joints3d"):
            j = rec["joints3d"]
            out[rec["person"], rec["frame"]] = {k: np.array(j[n], float) for k, n in NAMES.items() if j.get(n)}
            if rec.get("problem") == "facing_away":
                away.add((rec["person"], rec["frame"]))
    return out, time.process_time() - start, away


def angle(a: np.ndarray, b: np.ndarray) -> float:
    c = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


def score_camera(c, found_c, ids, ref3d, cams, ests: dict[str, dict]):
    """Errors per method; `ests` maps each estimator variant to its records (the first one's
    frames and coverage are the ones scored, for every method)."""
    est = next(iter(ests.values()))
    cam = cams[c]
    f_px = 0.5 * (cam["K"][0, 0] + cam["K"][1, 1])
    arm_len = {}
    for g, X in ref3d.items():
        for side, (s, e, w) in ARM.items():
            arm_len[g, side] = np.nanmedian(np.linalg.norm(X[:, e] - X[:, s], axis=-1)
                                            + np.linalg.norm(X[:, w] - X[:, e], axis=-1))  # fmt: skip
    methods = (*ests, *BASELINES)
    acc = {m: collections.defaultdict(list) for m in methods}
    visible, tracked, first_seen, first_angles = 0, 0, {}, {}
    any_est = bool(est)
    for f, people in enumerate(found_c):
        for p in people:
            g = ids[c].get(p.id)
            if g is None or g not in ref3d:
                continue
            visible += 1
            first_seen.setdefault(g, f)
            has = (p.id, f) in est
            if has:
                tracked += 1
                first_angles.setdefault(g, f)
            if any_est and not has:
                continue
            Xw = ref3d[g][f]
            Xc = Xw @ cam["R"].T + cam["t"]
            sh_mid = Xc[5:7].mean(0)
            hip_mid = Xc[11:13].mean(0)
            if not np.isfinite(sh_mid).all():
                continue
            down = hip_mid - sh_mid if np.isfinite(hip_mid).all() else np.array([0.0, 1.0, 0.0])
            k = sh_mid[2] / f_px  # metres per pixel at the shoulders' depth
            kp = p.keypoints
            for side, (s, e, w) in ARM.items():
                if not np.isfinite(Xc[[s, e, w]]).all():
                    continue
                truth = {e: Xc[e] - Xc[s], w: Xc[w] - Xc[s]}
                cand = {"flat lift": {j: np.array([*(kp[j, :2] - kp[s, :2]) * k, 0.0]) for j in (e, w)}}
                if p.world is not None:
                    cand["blazepose world"] = {j: p.world[j] - p.world[s] for j in (e, w)}
                for name, variant in ests.items():
                    if has and (p.id, f) in variant and all(j in variant[p.id, f] for j in (s, e, w)):
                        j3 = variant[p.id, f]
                        cand[name] = {j: (j3[j] - j3[s]) * k for j in (e, w)}
                for m, v in cand.items():
                    a = acc[m]
                    a["elbow"].append(100 * np.linalg.norm(v[e] - truth[e]) / arm_len[g, side])
                    a["wrist"].append(100 * np.linalg.norm(v[w] - truth[w]) / arm_len[g, side])
                    a["flex"].append(abs(angle(v[e], v[w] - v[e]) - angle(truth[e], truth[w] - truth[e])))
                    a["elev"].append(abs(angle(v[e], down) - angle(truth[e], down)))
    delays = [(first_angles[g] - first_seen[g]) / FPS for g in first_angles]
    return acc, visible, tracked, delays, len(first_seen)


def split_by_facing(into: dict, c, found_c, ids, ref3d, cams, est: dict, away: set) -> None:
    """Adds the camera's errors of `est` and the baselines, split by the records' facing flag."""
    for key, flag in FACING.items():
        part = {k: v for k, v in est.items() if (k in away) == flag}
        if part:
            for m, a in score_camera(c, found_c, ids, ref3d, cams, {FIRST: part})[0].items():
                for k, v in a.items():
                    into[key][m][k].extend(v)


def print_facing(by_facing: dict) -> None:
    print("by the records' facing: `facing_away` (the person's back to the camera, after the facing guard) or not")
    rows = [[key, len(a[FIRST]["flex"]), *(f"{np.mean(a[m]['flex']):.2f} / {np.mean(a[m]['elev']):.2f}" for m in a)]
            for key, a in by_facing.items() if a[FIRST]["flex"]]  # fmt: skip
    print(table(rows, ["records", "arm-frames", f"{FIRST}: flexion / elevation MAE", *BASELINES]))


# --breakdown: where the error comes from ------------------------------------------------------
SWAP = {5: 6, 6: 5, 7: 8, 8: 7, 9: 10, 10: 9}
BAD_2D = 20.0  # % of the arm's image length: the detection's arm is elsewhere
DEPTH_SHARE = 0.3  # a segment this much (of its length) along the camera's axis has a depth direction
NO_WORLD = EstimationOptions(ssga=SSGAConfig(prior_world=0.0))
CATEGORIES = ("labels swapped", "2D off > 20 %", "arm by the side", "arm raised > 90", "in between")


class _Projected:
    """A detection with its keypoints replaced by the reference projected into the camera
    (the file's distortion applied, confidence 1; 0 where the reference is unknown)."""

    def __init__(self, person, Xw: np.ndarray, cam: dict):
        self.id, self.world = person.id, person.world
        self.keypoints = project(Xw, cam)

    def to_protocol(self) -> PersonKeypoints:
        world = None if self.world is None else np.round(self.world, 3).tolist()
        return PersonKeypoints(id=self.id, keypoints=self.keypoints.tolist(), world=world)


def project(Xw: np.ndarray, cam: dict) -> np.ndarray:
    out = np.zeros((17, 3))
    ok = np.isfinite(Xw).all(-1)
    if ok.any():
        rvec, _ = cv2.Rodrigues(cam["R"])
        pts, _ = cv2.projectPoints(Xw[ok].reshape(-1, 1, 3), rvec, cam["t"], cam["K"], cam["dist"])
        out[ok, :2], out[ok, 2] = pts.reshape(-1, 2), 1.0
    return out


def _direction(truth: np.ndarray, estimate: np.ndarray) -> float:
    """1 when a segment pointing at least DEPTH_SHARE of its length towards or away from the
    camera is estimated pointing the same way, 0 when the other way, NaN when it lies near the
    image plane (or the method has no depth)."""
    if abs(truth[2]) < DEPTH_SHARE * np.linalg.norm(truth) or estimate[2] == 0:
        return np.nan
    return float(np.sign(truth[2]) == np.sign(estimate[2]))


def breakdown_rows(c, found_c, ids, ref3d, cams, est: dict) -> list[dict]:
    """One row per scored arm-frame: the 2D error of the detection against the reference's
    projection, whether its labels are swapped, the truth's angles, and each method's errors,
    among them `taiso estimate` and the flat lift fed the projection (perfect 2D)."""
    cam = cams[c]
    f_px = 0.5 * (cam["K"][0, 0] + cam["K"][1, 1])
    perfect = [[_Projected(p, ref3d[ids[c][p.id]][f], cam) for p in people if ids[c].get(p.id) in ref3d]
               for f, people in enumerate(found_c)]  # fmt: skip
    est_perfect = estimate(perfect, c)[0]
    est_perfect_flat = estimate(perfect, c, NO_WORLD)[0]
    est_perfect_persp = estimate(perfect, c, None, cam["K"])[0] if PERSPECTIVE in VARIANTS else {}
    rows = []
    for f, people in enumerate(found_c):
        for p in people:
            g = ids[c].get(p.id)
            if g not in ref3d or (p.id, f) not in est:
                continue
            Xc = ref3d[g][f] @ cam["R"].T + cam["t"]
            sh, hip = Xc[5:7].mean(0), Xc[11:13].mean(0)
            if not np.isfinite(sh).all():
                continue
            down = hip - sh if np.isfinite(hip).all() else np.array([0.0, 1.0, 0.0])
            k = sh[2] / f_px
            proj = project(ref3d[g][f], cam)
            for side, (s, e, w) in ARM.items():
                if not np.isfinite(Xc[[s, e, w]]).all():
                    continue
                arm = np.linalg.norm(Xc[e] - Xc[s]) + np.linalg.norm(Xc[w] - Xc[e])
                kp = p.keypoints
                off = np.mean([np.linalg.norm(kp[j, :2] - proj[j, :2]) for j in (s, e, w)]) * k / arm
                off_mirror = np.mean([np.linalg.norm(kp[j, :2] - proj[SWAP[j], :2]) for j in (s, e, w)]) * k / arm
                truth = {e: Xc[e] - Xc[s], w: Xc[w] - Xc[s]}
                flex_t, elev_t = angle(truth[e], truth[w] - truth[e]), angle(truth[e], down)
                cand = {"flat lift": {j: np.array([*(kp[j, :2] - kp[s, :2]) * k, 0.0]) for j in (e, w)},
                        "flat lift, perfect 2D": {j: np.array([*(proj[j, :2] - proj[s, :2]) * k, 0.0])
                                                  for j in (e, w)}}  # fmt: skip
                if p.world is not None:
                    cand["blazepose world"] = {j: p.world[j] - p.world[s] for j in (e, w)}
                for name, records in (
                    ("taiso estimate", est),
                    ("taiso estimate, perfect 2D", est_perfect),
                    ("  perfect 2D, without pose-model depth", est_perfect_flat),
                    ("  perfect 2D, the file's intrinsics", est_perfect_persp),
                ):
                    j3 = records.get((p.id, f))
                    if j3 and all(j in j3 for j in (s, e, w)):
                        cand[name] = {j: (j3[j] - j3[s]) * k for j in (e, w)}
                if off_mirror < off:
                    cat = CATEGORIES[0]
                elif 100 * off > BAD_2D:
                    cat = CATEGORIES[1]
                else:
                    cat = CATEGORIES[2] if elev_t < 30 else CATEGORIES[3] if elev_t > 90 else CATEGORIES[4]
                row = {"camera": c, "person": g, "frame": f, "side": side, "2D off %": 100 * off,
                       "category": cat, "true flexion": flex_t, "true elevation": elev_t}  # fmt: skip
                for m, v in cand.items():
                    row[m] = (
                        abs(angle(v[e], v[w] - v[e]) - flex_t),
                        abs(angle(v[e], down) - elev_t),
                        *(_direction(t, u) for t, u in ((truth[e], v[e]), (truth[w] - truth[e], v[w] - v[e]))),
                    )
                rows.append(row)
    return rows


BREAKDOWN_METHODS = ("taiso estimate", "taiso estimate, perfect 2D", "  perfect 2D, without pose-model depth",
                     "  perfect 2D, the file's intrinsics", "flat lift", "flat lift, perfect 2D",
                     "blazepose world")  # fmt: skip


def print_breakdown(rows: list[dict]) -> None:
    groups = [("all", rows)]
    for key in ("camera", "person", "category"):
        values = CATEGORIES if key == "category" else sorted({r[key] for r in rows})
        groups += [(f"{key} {v}", [r for r in rows if r[key] == v]) for v in values]
    methods = [m for m in BREAKDOWN_METHODS if any(m in r for r in rows)]
    out = []
    for name, rs in groups:
        if not rs:
            continue
        line = [name, len(rs), f"{100 * len(rs) / len(rows):.0f}", float(np.median([r["2D off %"] for r in rs]))]
        for m in methods:
            errs = [r[m] for r in rs if m in r]
            line.append(" / ".join(f"{np.mean([e[i] for e in errs]):.1f}" for i in (0, 1)) if errs else "n/a")
        out.append(line)
    print("where the error comes from: flexion / elevation MAE (deg) per group; 'perfect 2D' = the reference "
          "projected into the camera fed to the same estimator (what is left is the lifting error)")  # fmt: skip
    print(table(out, ["group", "arm-frames", "% of frames", "2D off median % arm", *methods]))
    total = sum(r["taiso estimate"][0] for r in rows)
    share = [[cat, f"{100 * sum(r['taiso estimate'][0] for r in rows if r['category'] == cat) / total:.0f}"]
             for cat in CATEGORIES]  # fmt: skip
    print(table(share, ["category", "% of the estimate's summed flexion error"]))
    depth = []
    for m in [m for m in methods if m not in ("flat lift", "flat lift, perfect 2D")]:
        rs = [r[m] for r in rows if m in r]
        upper, fore = (np.array([x[i] for x in rs]) for i in (2, 3))
        wrong = (upper == 0) | (fore == 0)
        flex = np.array([x[0] for x in rs])
        depth.append([m, f"{100 * np.nanmean(upper):.0f} ({np.isfinite(upper).sum()})",
                      f"{100 * np.nanmean(fore):.0f} ({np.isfinite(fore).sum()})", f"{100 * wrong.mean():.0f}",
                      float(flex[~wrong].mean()), float(np.median(flex[~wrong])),
                      float(flex[wrong].mean()) if wrong.any() else "n/a"])  # fmt: skip
    print(f"depth direction (towards / away from the camera) of segments >= {DEPTH_SHARE:.0%} along the camera axis")
    print(table(depth, ["method", "upper arm right % (n)", "forearm right % (n)", "% arm-frames with one wrong",
                        "flexion MAE, both right", "flexion median, both right",
                        "flexion MAE, one wrong"]))  # fmt: skip
    worst = sorted(rows, key=lambda r: -r["taiso estimate"][0])[:8]
    print("worst arm-frames (flexion error of taiso estimate)")
    print(table([[r["camera"], r["person"], r["frame"], r["side"], r["category"], float(r["2D off %"]),
                  float(r["true flexion"]), float(r["taiso estimate"][0]),
                  float(r.get("taiso estimate, perfect 2D", (np.nan,))[0])] for r in worst],
                ["camera", "person", "frame", "arm", "category", "2D off % arm", "true flexion", "error",
                 "error, perfect 2D"]))  # fmt: skip


def variants(sweep: list[str] | None, intrinsics: bool) -> dict[str, EstimationOptions]:
    """The estimator's rows: the ablation, or the depth priors' sweep; and the perspective row."""
    out = VARIANTS
    if sweep is not None:
        out = {"taiso estimate": EstimationOptions()} | {
            name: EstimationOptions(ssga=replace(SSGAConfig(), prior_behind=b, prior_frontal=f, prior_world=w))
            for name, (b, f, w) in prior_sweep(sweep).items()
        }
    return out | {PERSPECTIVE: EstimationOptions()} if intrinsics else out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--breakdown", action="store_true",
                    help="also decompose the error: perfect 2D (the reference projected), the detections' 2D error, "
                    "swapped labels, per camera / person / frame category, the worst frames")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0, help="the estimator's seed (default 0)")
    ap.add_argument("--sweep", nargs="*", metavar="B,F,W",
                    help="instead of the ablation rows, the depth priors' weights (prior_behind,prior_frontal,"
                    "prior_world) at these points, or with no points the grid of bench/common.py")  # fmt: skip
    ap.add_argument("--intrinsics", action="store_true",
                    help="also the estimator given the file's intrinsics (phones' streams declare none: "
                    "a typical phone's focal length is assumed)")  # fmt: skip
    ap.add_argument("--recording", choices=("multiperson", "singleperson"), default="multiperson",
                    help="the shared two-person recording (default), or Pose2Sim's single-person demo from its "
                    "PyPI wheel (the same four cameras; bench/pose2sim_demo.py fetches it once)")  # fmt: skip
    args = ap.parse_args()
    global SEED, VARIANTS
    SEED = args.seed
    VARIANTS = variants(args.sweep, args.intrinsics)
    cv2.setNumThreads(1)
    cams = calibration()
    videos = single_person() if args.recording == "singleperson" else MULTI / "videos"
    found = {}
    for c in CAMERAS:
        frames = read(videos / f"{c}.mp4")
        SIZES[c] = frames[0].shape[:2]
        found[c] = detect(frames)
    ids = identities(found, cams)
    ref3d = reference(found, ids, cams)
    rows, cover, breakdown, per_camera = [], [], [], []
    pooled = {m: collections.defaultdict(list) for m in (*VARIANTS, *BASELINES)}
    by_facing = {key: {m: collections.defaultdict(list) for m in (FIRST, *BASELINES)} for key in FACING}
    for c in CAMERAS:
        ests, secs, away = {}, 0.0, set()
        for name, options in VARIANTS.items():
            ests[name], spent, flagged = estimate(found[c], c, options, cams[c]["K"] if name == PERSPECTIVE else None)
            if name == FIRST:
                secs, away = spent, flagged
        acc, visible, tracked, delays, people = score_camera(c, found[c], ids, ref3d, cams, ests)
        split_by_facing(by_facing, c, found[c], ids, ref3d, cams, ests[FIRST], away)
        if args.breakdown:
            breakdown += breakdown_rows(c, found[c], ids, ref3d, cams, ests[FIRST])
        first = f"{max(delays):.2f} s" if delays else "never"
        cover.append([c, people, visible, tracked, 100 * tracked / max(visible, 1), first,
                      f"{1000 * secs / max(visible, 1):.1f}"])  # fmt: skip
        for m, a in acc.items():
            for k, v in a.items():
                pooled[m][k].extend(v)
        per_camera.append([c, len(acc["flat lift"]["flex"]),
                           *(" / ".join(f"{np.mean(acc[m][k]):.1f}" if acc[m][k] else "n/a" for k in ("flex", "elev"))
                             for m in acc)])  # fmt: skip
    for m, a in pooled.items():
        if not a["elbow"]:
            rows.append([m, 0, *["n/a"] * 10])
            continue
        row = [m, len(a["elbow"])]
        for k in ("elbow", "wrist"):
            row += [float(np.median(a[k])), float(np.percentile(a[k], 95))]
        row += [float(np.mean(a["flex"])), float(np.mean(a["elev"]))]
        rows.append(row)
    base = {r[0]: r for r in rows}
    out_rows = []
    for r in rows:
        ratios = []
        for b in BASELINES:
            ref = base[b]
            ok = isinstance(r[2], float) and isinstance(ref[2], float)
            ratios.append(" / ".join(f"{r[i] / ref[i]:.2f}" for i in (2, 4, 6, 7)) if ok else "n/a")
        out_rows.append([*r[:8], *ratios])
    print(f"pose2sim {args.recording}, 4 cameras x 100 frames, each camera alone against the 4-camera "
          "triangulation (arm-vector errors, % of arm length; angles in degrees)")  # fmt: skip
    print(table(out_rows, ["method", "arm-frames", "elbow med %", "elbow p95 %", "wrist med %", "wrist p95 %",
                           "elbow flexion MAE", "elevation MAE", "x flat (elbow, wrist med, flex, elev)",
                           "x world (same)"]))  # fmt: skip
    if not pooled[FIRST]["elbow"]:
        print("taiso estimate gave no angles on any camera: baselines scored on every visible frame")
    print()
    print("per camera: elbow flexion / upper-arm elevation MAE, degrees (a camera that sees a person from the "
          "side or behind gets the detector's worst 2D)")  # fmt: skip
    print(table(per_camera, ["camera", "arm-frames", *pooled]))
    print()
    print("coverage of the one-camera estimate (frames where the camera saw the person)")
    print(table(cover, ["camera", "people", "visible person-frames", "with angles", "% with angles",
                        "time to first angles (worst person)", "estimate CPU ms per person-frame"]))  # fmt: skip
    print("targets (issue 15): angles in >= 90 % of visible frames within 1 s; elbow flexion MAE <= 10 deg, "
          "elevation MAE <= 6 deg")  # fmt: skip
    print()
    print_facing(by_facing)
    if args.breakdown:
        print()
        print_breakdown(breakdown)


if __name__ == "__main__":
    main()
