"""Shared set-up of the estimation benchmarks: synthetic thesis poses through the tracker."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from server.estimation.arm_tracker import ArmTracker
from server.estimation.calibration import TPoseCalibrator
from server.estimation.dtw import OpenEndAligner, dtw
from server.estimation.keypoints import Keypoints2D
from server.estimation.projection import Perspective
from server.estimation.synthetic import Body, Camera, render, tpose_lead_in
from server.estimation.templates import load_template

LEAD_IN_S = 2.0


@dataclass
class Case:
    pose: str
    angles: np.ndarray  # (T, 2, 4) lead-in + template
    start: int  # first template frame
    keypoints: np.ndarray  # (T, 17, 3) camera 0
    arms_cam: np.ndarray  # (T, 2, 3, 3) ground truth arms in camera 0, metres
    camera: Camera
    body: Body


def make_case(pose: str, noise: float, drop: float, seed: int, outliers: float = 0.0) -> Case:
    tpl = load_template(pose)
    lead = tpose_lead_in(tpl.angles[0], LEAD_IN_S, fps=tpl.fps)
    angles = np.concatenate([lead, tpl.angles])
    cam, body = Camera(), Body()
    r = render(angles, [cam], body, noise_px=noise, drop_rate=drop, outlier_rate=outliers, seed=seed)
    return Case(pose, angles, len(lead), r.keypoints[0], cam.to_camera(r.arms_world), cam, body)


@dataclass
class Run:
    angles: np.ndarray  # (T', 2, 4) estimated on the evaluated frames
    joints: np.ndarray  # (T', 2, 3, 3) arm joints about each shoulder, stream units
    seconds: float
    frames: int


def calibrate(case: Case):
    cal = TPoseCalibrator()
    for k in case.keypoints[: case.start]:
        result = cal.push(Keypoints2D.from_triples(k))
        if result is not None:
            return result
    return cal.result()


def run(case: Case, optimiser, every: int = 1, guided: bool = False) -> Run:
    """Track from the end of the calibration; evaluate every `every`-th template frame."""
    calib = calibrate(case)
    cam = case.camera
    tracker = ArmTracker(1, optimiser, Perspective(cam.fx, cam.fy, cam.cx, cam.cy))
    tpl = load_template(case.pose).angles
    aligner = OpenEndAligner(tpl)
    # track the move out of the T-pose, then sample the template part
    frames = list(range(case.start - 30, case.start)) + list(range(case.start, len(case.angles), every))
    out_a, out_j = [], []
    m, prev = 0, None
    elapsed = 0.0
    for i in frames:
        kp = Keypoints2D.from_triples(case.keypoints[i][None])
        guide = None
        if guided and prev is not None and i >= case.start:
            nxt = min(m + (i - prev), len(tpl) - 1)
            guide = (tpl[nxt] - tpl[m])[None]
        t0 = time.perf_counter()
        f = tracker.step(kp, [calib], guide)
        elapsed += time.perf_counter() - t0
        if i >= case.start:
            m = aligner.push(f.angles[0], i - prev if i > case.start else 1)
            out_a.append(f.angles[0])
            arms = f.joints3d[0].copy()
            arms -= arms[:, :1]  # about each shoulder
            out_j.append(arms)
        prev = i
    return Run(np.array(out_a), np.array(out_j), elapsed, len(frames))


def errors(case: Case, res: Run, every: int = 1) -> dict[str, float]:
    idx = np.arange(case.start, len(case.angles), every)
    gt = case.arms_cam[idx]
    gt = gt - gt[:, :, :1]
    scale = case.camera.fx / case.arms_cam[idx, :, 0, 2]  # metres -> units at the shoulder depth
    est_m = res.joints / scale[..., None, None]
    err = np.linalg.norm(est_m[:, :, 1:] - gt[:, :, 1:], axis=-1) / case.body.arm_length * 100  # (T, 2, 2)
    mae = np.degrees(np.abs(res.angles - case.angles[idx]))[..., 1:].mean()
    return {
        "elbow_med": float(np.median(err[:, :, 0])), "elbow_p95": float(np.percentile(err[:, :, 0], 95)),
        "wrist_med": float(np.median(err[:, :, 1])), "wrist_p95": float(np.percentile(err[:, :, 1], 95)),
        "mae_deg": float(mae), "dtw": dtw(res.angles, case.angles[idx]),
        "ms_per_frame": 1000 * res.seconds / res.frames,
    }  # fmt: skip


def table(rows: list[list], header: list[str]) -> str:
    cells = [header] + [[f"{c:.2f}" if isinstance(c, float) else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = [" | ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    return "\n".join(lines)


# Depth priors' weights swept jointly (issue 15): prior_behind x prior_frontal x prior_world
SWEEP_GRID = ((0.002, 0.005, 0.02), (0.0002, 0.001, 0.003), (0.05, 0.15))


def prior_sweep(points: list[str] | None = None) -> dict[str, tuple[float, float, float]]:
    """label -> (prior_behind, prior_frontal, prior_world): `points` ("B,F,W" each) or, when none
    are given, the whole SWEEP_GRID."""
    if points:
        triples = [tuple(float(x) for x in p.split(",")) for p in points]
        if any(len(t) != 3 for t in triples):
            raise SystemExit("--sweep takes B,F,W triples (prior_behind,prior_frontal,prior_world)")
    else:
        triples = [(b, f, w) for b in SWEEP_GRID[0] for f in SWEEP_GRID[1] for w in SWEEP_GRID[2]]
    return {f"behind {b:g} frontal {f:g} world {w:g}": (b, f, w) for b, f, w in triples}
