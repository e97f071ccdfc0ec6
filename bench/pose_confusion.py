"""Table 5.1 (issue 6): confusion matrix of the five calisthenics poses, estimated from keypoints.

Run: .venv/bin/python bench/pose_confusion.py [--seeds 3] [--agents 100 --iterations 250]
Synthetic streams: per pose and seed, a T-pose (calibration), a 1 s move from rest into the pose,
a 3 s hold (the T-pose is held 4 s: with 10 % dropped joints about half of its frames are
rejected by the calibrator), rendered into the thesis camera at σ = 2 and 5 px with 10 % dropped joints; each seed
also shifts the held posture by a personal offset (Gaussian, 0.08 rad per angle) so that nobody
holds the template exactly. Frames are estimated by the real PersonPipeline with the reduced
real-time SSGA budget (server.estimation.pipeline.REALTIME_SSGA, 100 agents × 250 iterations; the
thesis's is 300 × 900). Rows: truth; columns: the per-frame classification (`frame`) and the game's
held pose after hysteresis (`held`, server.games.pose_hold). The hold frames are scored from 0.3 s
(frame) / 0.8 s (held) after the pose is reached. Recorded streams (tests/data/streams/*.jsonl,
camera 0, every person): the truth of a frame is the classification of the exact angles it was
rendered from, scored where that has been one pose with confidence ≥ 0.9 for the last 0.3 s
(frame) / 0.8 s (held). A frame the pipeline could not track (no shoulders) is `not_seen`, a miss.
Thesis diagonal 0.74–0.94; target ≥ 0.97 for every pose.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import table
from server.estimation.kinematics import T_POSE
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import REALTIME_SSGA, PersonPipeline, PipelineConfig
from server.estimation.poses import REST_ANGLES, classify
from server.estimation.synthetic import Camera, render, tpose_lead_in
from server.estimation.templates import CALISTHENICS_POSES, load_template
from server.games.pose_hold import PoseHold
from server.protocol.stream import keypoint_array, read_stream

FPS = 30.0
THESIS = (0.74, 0.94)
TARGET = 0.97
COLUMNS = (*CALISTHENICS_POSES, "rest", "unknown", "not_seen")
CALIBRATION_HOLD_S = 4.0  # 10 % dropped joints reject ~half the T-pose frames; 2 s is not always enough


def synthetic_case(pose: str, seed: int) -> tuple[np.ndarray, int, int]:
    """Angles (T, 2, 4), first hold frame, number of hold frames."""
    rng = np.random.default_rng(1000 + seed)
    held = load_template(pose).held + rng.normal(0.0, 0.08, (2, 4))
    lead = tpose_lead_in(REST_ANGLES, CALIBRATION_HOLD_S, 1.0, FPS)
    u = (0.5 - 0.5 * np.cos(np.pi * np.arange(1, 31) / 31))[:, None, None]
    move = REST_ANGLES * (1 - u) + held * u
    hold = np.repeat(held[None], int(3 * FPS), axis=0)
    return np.concatenate([lead, move, hold]), len(lead) + len(move), len(hold)


def estimate(keypoints: np.ndarray, times: np.ndarray, ssga: SSGAConfig, cam: Camera, seed: int):
    pipe = PersonPipeline(PipelineConfig(ssga=ssga, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy)), seed=seed)
    hold = PoseHold()
    frame_labels, held_labels = [], []
    for k, t in zip(keypoints, times, strict=True):
        ev = pipe.push(k, float(t))
        tracked = ev.status == "tracking"
        if tracked:
            hold.update(float(t), ev.pose, ev.pose_confidence)
        else:
            hold.expire(float(t))
        if ev.status == "calibrating":
            frame_labels.append(None)
            held_labels.append(None)
            continue
        frame_labels.append(ev.pose if tracked else "not_seen")
        held_labels.append(hold.held or ("unknown" if tracked else "not_seen"))
    return frame_labels, held_labels


def add(matrix: dict, truth: str, predicted: str | None) -> None:
    if predicted is None:  # still calibrating: not a recognition result, counted apart
        matrix["not calibrated"] = matrix.get("not calibrated", 0) + 1
        return
    row = matrix.setdefault(truth, dict.fromkeys(COLUMNS, 0))
    label = predicted if predicted in COLUMNS else "unknown"
    row[label] += 1


def show(title: str, matrix: dict) -> list[float]:
    rows, diagonal = [], []
    for truth in (*CALISTHENICS_POSES, "rest"):
        counts = matrix.get(truth)
        if not counts or not sum(counts.values()):
            continue
        n = sum(counts.values())
        share = [counts[c] / n for c in COLUMNS]
        if truth in CALISTHENICS_POSES:
            diagonal.append(counts[truth] / n)
        rows.append([truth, n, *share, counts.get(truth, 0) / n / TARGET])
    print(
        f"\n{title}"
        + (f" ({matrix['not calibrated']} frames not calibrated, left out)" if matrix.get("not calibrated") else "")
    )
    print(table(rows, ["truth \\ predicted", "frames", *COLUMNS, "diag/target"]))
    return diagonal


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--agents", type=int, default=REALTIME_SSGA.agents)
    parser.add_argument("--iterations", type=int, default=REALTIME_SSGA.iterations)
    args = parser.parse_args()
    ssga = SSGAConfig(agents=args.agents, iterations=args.iterations)
    cam = Camera()
    print(f"SSGA budget {ssga.agents} agents x {ssga.iterations} iterations (thesis 300 x 900)")
    summary = []
    for noise in (2.0, 5.0):
        frame_m: dict = {}
        held_m: dict = {}
        for p, pose in enumerate(CALISTHENICS_POSES):
            for seed in range(args.seeds):
                angles, start, n = synthetic_case(pose, seed)
                kps = render(angles, [cam], noise_px=noise, drop_rate=0.10, seed=100 * p + seed).keypoints[0]
                frames, held = estimate(kps, np.arange(len(angles)) / FPS, ssga, cam, seed)
                for i in range(start + int(0.3 * FPS), start + n):
                    add(frame_m, pose, frames[i])
                for i in range(start + int(0.8 * FPS), start + n):
                    add(held_m, pose, held[i])
        for name, m in (("frame", frame_m), ("held", held_m)):
            diag = show(f"synthetic, sigma = {noise:g} px, 10 % dropped joints, {name}", m)
            summary.append([f"synthetic {noise:g} px", name, min(diag), float(np.mean(diag)), min(diag) / TARGET])
    frame_m, held_m = recorded_matrices(ssga)
    for name, m in (("frame", frame_m), ("held", held_m)):
        diag = show(f"recorded streams (tests/data/streams), {name}", m)
        if diag:
            summary.append(["recorded", name, min(diag), float(np.mean(diag)), min(diag) / TARGET])
    print(f"\nsummary: diagonal per pose (thesis {THESIS[0]}–{THESIS[1]}, target >= {TARGET})")
    print(table(summary, ["streams", "classifier", "min diagonal", "mean diagonal", "min/target"]))


def recorded_matrices(ssga: SSGAConfig) -> tuple[dict, dict]:
    """Per-frame and held confusion counts on the recorded streams, scored where the truth has
    been one pose for 0.3 s (frame) or 0.8 s (held)."""
    frame_m: dict = {}
    held_m: dict = {}
    for path in sorted(glob.glob("tests/data/streams/*.jsonl")):
        stream = read_stream(path)
        meta, info = stream.header.meta, stream.header.cameras[0]
        if "template" not in meta:  # e.g. the boccia throwers: no exercise to score poses against
            continue
        tpl = load_template(meta["template"]).angles
        frames = [f for f in stream.frames if f.camera == info.id]
        lead = int(round(float(meta.get("tpose_seconds", 2.0)) * stream.header.fps))
        if (len(frames) - lead) % len(tpl):
            print(f"{path}: frame count does not match its template; skipped")
            continue
        truth_angles = np.concatenate([np.repeat(T_POSE[None], lead, 0), *[tpl] * ((len(frames) - lead) // len(tpl))])
        truth = [classify(a) for a in truth_angles]
        k = info.intrinsics
        pcam = Camera(fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy)
        for person in range(len(frames[0].people)):
            kps = np.array([keypoint_array(f.people[person]) for f in frames])
            got, held = estimate(kps, np.array([f.t for f in frames]), ssga, pcam, person)
            for i, (label, conf, _) in enumerate(truth):
                if i < lead or conf < 0.9 or label not in COLUMNS:
                    continue
                steady = [t[0] == label and t[1] >= 0.9 for t in truth[max(0, i - int(0.8 * FPS)) : i]]
                if all(steady[-int(0.3 * FPS) :]):
                    add(frame_m, label, got[i])
                if all(steady) and len(steady) == int(0.8 * FPS):
                    add(held_m, label, held[i])
    return frame_m, held_m


if __name__ == "__main__":
    main()
