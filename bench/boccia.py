"""Boccia hardware benchmark: thesis Fig. 5.13 protocol on simulated IR sequences, and closed loop.

Tracking: for 1, 5, 6, 7, 8 balls and 100-400 NNEA particles, the two-level evolutionary tracker
and the OpenCV baseline (threshold + connected components + nearest neighbour) run on the very
same rendered 640x480 frames; detection rate, position error, identity switches per 1000 frames
and frames/s per core: frames per CPU-second of this process, with OpenCV and BLAS pinned to
one thread (CPU time, not wall time, because the machine is shared; rendering is not timed).
Closed loop: a ball is aimed (heading calibration from the camera) and driven by the fuzzy
controller to a random point; success = it stops within 5 cm (ground truth of the simulator).

    .venv/bin/python bench/boccia.py            # full run (a few minutes)
    .venv/bin/python bench/boccia.py --quick    # smoke run
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from server.games.robots.aiming import aim  # noqa: E402
from server.games.robots.baseline_tracker import BaselineTracker  # noqa: E402
from server.games.robots.navigation import BallNavigator, drive_to  # noqa: E402
from server.games.robots.nnea import NNEAParams  # noqa: E402
from server.games.robots.sequences import TruthFrame, simulated_sequence  # noqa: E402
from server.games.robots.sim_driver import SimulatedCourt  # noqa: E402
from server.games.robots.tracker import BallTracker, Track, TrackerParams  # noqa: E402
from server.games.robots.tracking_metrics import TrackingScore  # noqa: E402
from server.games.robots.world import CourtWorld  # noqa: E402


def score_run(frames: list[TruthFrame], update, warmup: int) -> tuple[TrackingScore, float]:
    """Score after the first `warmup` frames (initial acquisition); time every frame."""
    score = TrackingScore()
    elapsed = 0.0
    for k, tf in enumerate(frames):
        t0 = time.process_time()
        tracks: list[Track] = update(tf.frame)
        elapsed += time.process_time() - t0
        if k < warmup:
            continue
        ids = np.array([t.id for t in tracks])
        pos = np.array([[t.x, t.y] for t in tracks]).reshape(-1, 2)
        score.add(tf.positions_px, tf.visible, ids, pos)
    return score, len(frames) / elapsed


def tracking_table(balls: list[int], particles: list[int], n_frames: int, seeds: list[int], warmup: int) -> None:
    print(
        f"Tracking ({n_frames} frames x {len(seeds)} sequences per row, 30 fps, legs walking "
        "over balls, collisions; detection = within 5 px of a ball less than half hidden;"
    )
    print(f"scores from frame {warmup} on (initial acquisition excluded), speed over all frames)")
    head = (
        f"{'balls':>5} {'tracker':>12} {'det %':>7} {'err px':>7} {'sw/1000':>8} "
        f"{'fps/core':>9} {'det vs base':>11} {'fps vs base':>11}"
    )
    print(head)
    print("-" * len(head))
    for n in balls:
        rows = []
        base_total = TrackingScore()
        base_fps = []
        ours = {p: (TrackingScore(), []) for p in particles}
        for seed in seeds:
            frames = list(simulated_sequence(n, n_frames, seed=seed))
            baseline = BaselineTracker()
            s, fps = score_run(frames, lambda f, b=baseline: b.update(f)[0], warmup)
            _accumulate(base_total, s)
            base_fps.append(fps)
            for p in particles:
                tracker = BallTracker(params=TrackerParams(nnea=NNEAParams(particles=p)), seed=seed)
                s, fps = score_run(frames, lambda f, t=tracker: t.update(f).tracks, warmup)
                _accumulate(ours[p][0], s)
                ours[p][1].append(fps)
        b_fps = float(np.mean(base_fps))
        for p in particles:
            s, fps = ours[p][0], float(np.mean(ours[p][1]))
            rows.append((f"NNEA-{p}", s, fps))
        rows.append(("OpenCV", base_total, b_fps))
        for name, s, fps in rows:
            print(
                f"{n:>5} {name:>12} {100 * s.detection_rate:>7.2f} {s.mean_error_px:>7.2f} "
                f"{s.switches_per_1000:>8.2f} {fps:>9.0f} "
                f"{s.detection_rate / max(base_total.detection_rate, 1e-9):>11.3f} "
                f"{fps / b_fps:>11.2f}"
            )
    print()


def _accumulate(total: TrackingScore, s: TrackingScore) -> None:
    total.visible += s.visible
    total.detected += s.detected
    total.error_sum += s.error_sum
    total.switches += s.switches
    total.frames += s.frames


def closed_loop(trials: int) -> None:
    print(
        f"Closed loop ({trials} trials: aim, then drive one of 3 balls to a random point "
        ">= 0.4 m away; success = stops within 5 cm)"
    )
    errors, times, offsets, reasons = [], [], [], []
    for trial in range(trials):
        world = CourtWorld(3, seed=500 + trial)
        world.scatter(min_gap=0.3, edge_gap=0.35)
        court = SimulatedCourt(world)
        tracker = BallTracker(seed=trial)
        for _ in range(10):
            tracker.update(court.step())
        result = aim("ball0", court.step, tracker, court.driver)
        if not result.ok:
            reasons.append(f"aim:{result.reason}")
            errors.append(math.inf)
            continue
        offsets.append(abs(math.degrees(math.remainder(result.heading_offset - world.heading_offset[0], 2 * math.pi))))
        rng = np.random.default_rng(trial)
        x0, y0, x1, y1 = world.geometry.court_bounds
        while True:
            target = rng.uniform((x0 + 0.3, y0 + 0.3), (x1 - 0.3, y1 - 0.3))
            if (
                np.linalg.norm(target - world.pos[0]) > 0.4
                and np.linalg.norm(world.pos[1:] - target, axis=1).min() > 0.15
            ):
                break
        t0 = world.time
        nav = BallNavigator(result.heading_offset)
        r = drive_to(court.step, tracker, court.driver, "ball0", result.track_id, nav, world.geometry.to_px(target))
        reasons.append(r.reason)
        errors.append(float(np.linalg.norm(world.pos[0] - target)))
        times.append(world.time - t0)
    e = np.array(errors)
    ok = e < 0.05
    finite = e[np.isfinite(e)]
    print(f"  success {ok.sum()}/{trials} = {100 * ok.mean():.1f} %  (target >= 95 %)")
    if len(finite):
        print(
            f"  final error median {100 * np.median(finite):.1f} cm, "
            f"95th percentile {100 * np.percentile(finite, 95):.1f} cm, "
            f"max {100 * finite.max():.1f} cm"
        )
    if times:
        print(f"  time to stop: median {np.median(times):.1f} s; aiming error median {np.median(offsets):.1f} deg")
    failures = [r for r in reasons if r != "arrived"]
    print(f"  outcomes other than 'arrived': {failures or 'none'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--seeds", type=int, default=2, help="sequences per ball count")
    ap.add_argument("--balls", default="1,5,6,7,8")
    ap.add_argument("--particles", default="100,200,300,400")
    ap.add_argument("--trials", type=int, default=40, help="closed-loop trials")
    ap.add_argument("--warmup", type=int, default=30, help="frames of initial acquisition")
    ap.add_argument("--quick", action="store_true", help="150 frames, 1 sequence, 5 trials")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    if args.quick:
        args.frames, args.seeds, args.trials = 150, 1, 5
    balls = [int(b) for b in args.balls.split(",")]
    particles = [int(p) for p in args.particles.split(",")]
    tracking_table(balls, particles, args.frames, list(range(args.seeds)), args.warmup)
    closed_loop(args.trials)


if __name__ == "__main__":
    main()
