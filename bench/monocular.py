"""One camera without a T-pose (issue 15): accuracy against a flat lift, a cue ablation, speed.

Run: .venv/bin/python bench/monocular.py [--seeds 2] [--only accuracy|ablation|speed]

SYNTHETIC data only (server.estimation.synthetic: the exercise templates on the synthetic body,
the thesis camera 2 m away, sigma = 2 px, 5 % dropped joints, 2 % outliers of up to 40 px). This
is NOT the evaluation on real people's motion capture that issue 15 asks for (point 4); it checks
the start-up path and measures what each cue does on motion whose truth is exact.

Per template, with the real PersonPipeline at the server's budget (REALTIME_SSGA):
- "no T-pose": the motion alone, lengths from the stream (the default path now);
- "T-pose first": the same motion after a 2 s T-pose (scored on the motion's frames only);
- "flat": the baseline that puts elbow and wrist at the shoulder's depth (2D back-projected).
Errors are convention-free: elbow and wrist position about the shoulder as % of arm length
(median, 95th percentile, worst and its frame), elbow flexion (angle between upper arm and
forearm) and upper-arm elevation (angle from straight down) MAE in degrees.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import table
from server.estimation.arm_observation import ArmObservation
from server.estimation.kinematics import arm_points
from server.estimation.optimisers import SSGA, SSGAConfig
from server.estimation.pipeline import REALTIME_SSGA, PersonPipeline, PipelineConfig
from server.estimation.synthetic import Body, Camera, render, tpose_lead_in
from server.estimation.templates import list_templates, load_template

FPS = 30.0
CAM = Camera()
DEPTH = 2.0  # the synthetic person's shoulders are 2 m from the camera
ARM = Body().arm_length


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = (a * b).sum(-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1) + 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1, 1)))


def metrics(est: np.ndarray, truth: np.ndarray) -> dict:
    """est, truth (T, 2 sides, 3 joints, 3) metres about each shoulder."""
    err = np.linalg.norm(est - truth, axis=-1)[..., 1:] / ARM * 100  # (T, 2, 2) elbow, wrist
    down = np.array([0.0, 1.0, 0.0])

    def flex(p: np.ndarray) -> np.ndarray:
        return 180.0 - _angle(p[..., 0, :] - p[..., 1, :], p[..., 2, :] - p[..., 1, :])

    def elev(p: np.ndarray) -> np.ndarray:
        return _angle(p[..., 1, :] - p[..., 0, :], down)

    worst = np.unravel_index(np.argmax(err[..., 1]), err[..., 1].shape)
    return {
        "elbow": err[..., 0].ravel(),
        "wrist": err[..., 1].ravel(),
        "worst_frame": int(worst[0]),
        "flex": np.abs(flex(est) - flex(truth)).ravel(),
        "elev": np.abs(elev(est) - elev(truth)).ravel(),
    }


def flat_lift(keypoints: np.ndarray) -> np.ndarray:
    """Elbow and wrist back-projected at the shoulder's depth, about the shoulder (T, 2, 3, 3); a
    dropped joint keeps its last seen position (as the pipeline repeats an unseen arm's angles)."""
    xy = keypoints[..., :2].copy()
    for t in range(1, len(xy)):
        gone = ~np.isfinite(xy[t]).all(-1)
        xy[t, gone] = xy[t - 1, gone]
    ray = np.stack([(xy[..., 0] - CAM.cx) / CAM.fx, (xy[..., 1] - CAM.cy) / CAM.fy], -1) * DEPTH
    arms = np.stack([ray[:, [5, 7, 9]], ray[:, [6, 8, 10]]], 1)  # (T, 2, 3, 2)
    arms = arms - arms[:, :, :1]
    out = np.concatenate([arms, np.zeros(arms.shape[:-1] + (1,))], -1)
    return np.where(np.isfinite(out), out, 0.0)


def run(angles: np.ndarray, seed: int, ssga: SSGAConfig, lead: int = 0, start: bool = True,
        template: str | None = None) -> tuple:  # fmt: skip
    r = render(angles, [CAM], noise_px=2.0, drop_rate=0.05, outlier_rate=0.02, outlier_px=40.0, seed=seed)
    config = PipelineConfig(ssga=ssga, intrinsics=(CAM.fx, CAM.fy, CAM.cx, CAM.cy))
    pipe = PersonPipeline(config, seed=seed, template=template)
    if not start:
        pipe.tracker.start = None
    events = [pipe.push(k, i / FPS) for i, k in enumerate(r.keypoints[0])][lead:]
    truth = (r.arms_world - r.arms_world[:, :, :1])[lead:]
    px = CAM.fx / DEPTH  # pixels per metre at the shoulders' depth
    est = np.array([e.joints3d if e.joints3d is not None else np.zeros((2, 3, 3)) for e in events]) / px
    est = est - est[:, :, :1]
    tracked = np.mean([e.status == "tracking" for e in events])
    return metrics(est, truth), metrics(flat_lift(r.keypoints[0])[lead:], truth), tracked


def summary(m: dict) -> list:
    w = m["wrist"]
    return [
        np.median(m["elbow"]),
        np.percentile(m["elbow"], 95),
        np.median(w),
        np.percentile(w, 95),
        w.max(),
        m["flex"].mean(),
        m["elev"].mean(),
    ]


def pooled(ms: list[dict]) -> dict:
    return {k: np.concatenate([m[k] for m in ms]) for k in ("elbow", "wrist", "flex", "elev")}


def accuracy(seeds: int) -> None:
    print("## Accuracy, one camera (synthetic): % of arm length, degrees; flat = every joint at the shoulder's depth")
    rows = []
    for name in list_templates():
        motion = load_template(name).angles
        lead = tpose_lead_in(motion[0])
        ours, tposed, flat, start = [], [], [], []
        for seed in range(seeds):
            m, f, tracked = run(motion, seed, REALTIME_SSGA)
            ours.append(m)
            flat.append(f)
            start.append(tracked)
            tposed.append(run(np.concatenate([lead, motion]), seed, REALTIME_SSGA, lead=len(lead))[0])
        o, t, fl = pooled(ours), pooled(tposed), pooled(flat)
        so, st, sf = summary(o), summary(t), summary(fl)
        rows.append(
            [
                name,
                100 * np.mean(start),
                *so[:5],
                so[5],
                so[6],
                st[2],
                st[3],
                sf[2],
                sf[3],
                so[2] / sf[2],
                so[3] / sf[3],
            ]
        )
    print(table(rows, ["template", "tracked %", "elbow med", "elbow p95", "wrist med", "wrist p95", "wrist worst",
                       "flex MAE°", "elev MAE°", "T-pose wrist med", "T-pose wrist p95", "flat wrist med",
                       "flat wrist p95", "wrist med / flat", "wrist p95 / flat"]))  # fmt: skip


def _angles(name: str) -> np.ndarray:
    return load_template(name).angles


def _cue(ssga: SSGAConfig = REALTIME_SSGA, start: bool = True, template: bool = False):
    """An ablation row: (template name, seed) -> metrics with these settings."""
    return lambda n, s: run(_angles(n), s, ssga, start=start, template=n if template else None)[0]


ABLATION = {
    "default": _cue(),
    "no shoulder limits": _cue(replace(REALTIME_SSGA, shoulder_limits=0.0)),
    "no re-seeding": _cue(replace(REALTIME_SSGA, reseed=0.0)),
    "least-depth prior x50 (0.01 per px^2)": _cue(replace(REALTIME_SSGA, prior_frontal=0.01)),
    "no depth prior": _cue(replace(REALTIME_SSGA, prior_behind=0.0, prior_frontal=0.0)),
    "smoothness 0.01 (per px^2 at 30 fps)": _cue(replace(REALTIME_SSGA, smoothness=0.01)),
    "smoothness 0.05": _cue(replace(REALTIME_SSGA, smoothness=0.05)),
    "DTW-SSGA guide (the motion is the template: an upper bound)": _cue(template=True),
    "start from the whole range": _cue(start=False),
    "no temporal tracking (fresh every frame)": lambda n, s: _fresh_each_frame(_angles(n), s, REALTIME_SSGA),
}


def ablation(seeds: int) -> None:
    print("## Ablation, no T-pose (synthetic, every template pooled): wrist error % of arm length")
    rows = []
    for label, estimate in ABLATION.items():
        ms = [estimate(name, seed) for name in list_templates() for seed in range(seeds)]
        s = summary(pooled(ms))
        rows.append([label, s[2], s[3], s[4], s[5], s[6]])
    print(table(rows, ["cue", "wrist med", "wrist p95", "wrist worst", "flex MAE°", "elev MAE°"]))


def _fresh_each_frame(motion: np.ndarray, seed: int, cfg: SSGAConfig) -> dict:
    r = render(motion, [CAM], noise_px=2.0, drop_rate=0.05, outlier_rate=0.02, outlier_px=40.0, seed=seed)
    pipe = PersonPipeline(PipelineConfig(ssga=cfg, intrinsics=(CAM.fx, CAM.fy, CAM.cx, CAM.cy)), seed=seed)
    pipe.tracker.start = None
    events = []
    for i, k in enumerate(r.keypoints[0]):
        pipe.tracker.optimiser.reset()
        pipe.tracker.started[:] = False
        events.append(pipe.push(k, i / FPS))
    px = CAM.fx / DEPTH
    est = np.array([e.joints3d if e.joints3d is not None else np.zeros((2, 3, 3)) for e in events]) / px
    return metrics(est - est[:, :, :1], r.arms_world - r.arms_world[:, :, :1])


def speed(people: int = 8, repeats: int = 20) -> None:
    print(f"## Speed: person-frames/s, {people} people batched, one core, thesis budget (300 x 900)")
    rng = np.random.default_rng(0)
    lanes = 2 * people
    side = np.tile([0, 1], people)
    truth = np.stack([rng.uniform([-1, -1, 0.2, 0.2], [1, 1, 2.0, 2.0]) for _ in range(lanes)])
    truth[side == 1, 2:] *= -1
    pts = np.stack([arm_points(truth[i], 106.0, 88.0, ("left", "right")[side[i]]) for i in range(lanes)])
    anchor = np.tile([600.0, 400.0], (lanes, 1))
    obs = ArmObservation.orthographic(pts[:, 1:, :2] + anchor[:, None], np.ones((lanes, 2)),
                                      np.tile([106.0, 88.0], (lanes, 1)), side, anchor)  # fmt: skip
    rows = []
    previous = SSGAConfig(shoulder_limits=0.0, reseed=0.0)
    for label, cfg in (
        ("default (limits, re-seeding)", SSGAConfig()),
        ("limits and re-seeding off (the previous default)", previous),
    ):
        opt = SSGA(cfg, seed=0)
        opt.solve(obs)
        t0 = time.perf_counter()
        for _ in range(repeats):
            opt.solve(obs)
        rows.append([label, people * repeats / (time.perf_counter() - t0)])
    base = rows[1][1]
    print(table([[*r, r[1] / 500, r[1] / base] for r in rows],
                ["", "person-frames/s", "ratio to target 500", "ratio to previous default"]))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="noise seeds per template (default: 2)")
    ap.add_argument("--only", choices=("accuracy", "ablation", "speed"))
    args = ap.parse_args()
    if args.only in (None, "speed"):
        speed()
    if args.only in (None, "accuracy"):
        accuracy(args.seeds)
    if args.only in (None, "ablation"):
        ablation(args.seeds)


if __name__ == "__main__":
    main()
