"""Depth-camera skeleton benchmark (issue 20): GNG-U + PSO on generated depth scenes.

Run: .venv/bin/python bench/depth_skeleton.py [--quick]
Scenes (server/estimation/depth/synthetic.py): a capsule body, three sizes with their own limb
proportions, doing five arm motions in front of a 320x240 Kinect-class camera with sensor noise,
lost pixels and a room behind. Every variant fits the same frames after the same T-pose; errors are
the four arm joints (elbows, wrists) in centimetres over every tracked frame after calibration.
Variants: ours (default), ablations of our two changes to the thesis's fitness, and the baseline
"points": the same fit on 300 raw foreground points per frame, no GNG.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from server.estimation.depth.body import ARM_JOINTS, BodyShape, arm_angles, joints
from server.estimation.depth.foreground import Foreground
from server.estimation.depth.frames import point_cloud
from server.estimation.depth.gng import GNGU
from server.estimation.depth.pipeline import TPOSE_FRAMES
from server.estimation.depth.skeleton import SkeletonConfig, SkeletonFitter
from server.estimation.depth.synthetic import MOTIONS, DepthScene

SHAPES = {
    "small": replace(BodyShape().scaled(0.85), l2=0.85 * 0.24 * 0.9),  # a shorter forearm than the priors
    "medium": BodyShape(),
    "tall": replace(BodyShape().scaled(1.1), l1=1.1 * 0.29 * 1.08),
}
VARIANTS = {
    "ours": SkeletonConfig(),
    "axis distance (as printed)": SkeletonConfig(surface=False),
    "no coverage term": SkeletonConfig(coverage=0.0),
    "points, no GNG (baseline)": SkeletonConfig(),
}


def run_scene(scene: DepthScene, config: SkeletonConfig, raw_points: bool, seed: int):
    fg = Foreground()
    fg.set_background(scene.background())
    gng, fitter = GNGU(seed=seed), SkeletonFitter(config=config, seed=seed)
    rng = np.random.default_rng(seed)
    errors, seconds, frames = [], 0.0, 0
    for frame, q in scene.render():
        t0 = time.perf_counter()
        pts = point_cloud(frame.depth_mm, frame.intrinsics, fg.mask(frame.depth_mm))
        if raw_points:
            nodes = pts[rng.choice(len(pts), min(300, len(pts)), replace=False)]
            weights = np.ones(len(nodes))
        else:
            gng.fit(pts)
            nodes, weights, _ = gng.nodes()
        if frame.index == TPOSE_FRAMES:
            fitter.calibrate(nodes, weights)
        if frame.index >= TPOSE_FRAMES:
            qq, root = fitter.fit(nodes, weights)
            seconds += time.perf_counter() - t0
            frames += 1
            if frame.index >= scene.tpose_frames:
                truth = joints(scene.shape, q, np.asarray(scene.root))
                est = joints(fitter.shape, qq, root)
                errors.append(np.linalg.norm(est[list(ARM_JOINTS)] - truth[list(ARM_JOINTS)], axis=1))
                assert arm_angles(qq).shape == (2, 4)
    return np.concatenate(errors) * 100, seconds, frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one size, two motions, 60 frames")
    ap.add_argument("--seeds", type=int, default=1)
    args = ap.parse_args()
    shapes = {"medium": SHAPES["medium"]} if args.quick else SHAPES
    motions = list(MOTIONS)[:2] if args.quick else list(MOTIONS)
    frames = 60 if args.quick else 110
    print("## Arm joint error (elbows and wrists), cm, every tracked frame after the T-pose")
    print("| variant | median | p95 | worst | worst scene | frames/s (1 core) | median ÷ ours |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    ours_median = None
    for name, config in VARIANTS.items():
        all_err, secs, n, worst = [], 0.0, 0, (0.0, "")
        for sname, shape in shapes.items():
            for motion in motions:
                for seed in range(args.seeds):
                    scene = DepthScene(motion=motion, shape=shape, frames=frames, seed=seed)
                    err, s, f = run_scene(scene, config, name.startswith("points"), seed)
                    all_err.append(err)
                    secs, n = secs + s, n + f
                    if err.max() > worst[0]:
                        worst = (float(err.max()), f"{sname}/{motion}")
        e = np.concatenate(all_err)
        med = float(np.median(e))
        ours_median = ours_median or med
        print(f"| {name} | {med:.1f} | {np.percentile(e, 95):.1f} | {worst[0]:.1f} | {worst[1]} | "
              f"{n / secs:.0f} | {med / ours_median:.2f} |")
    print("\nTarget (issue 20): median ≤ 5 cm for the arms; ≥ 30 frames/s per core at 320x240 "
          "(frames/s counts foreground, GNG-U and the fit; not the renderer).")


if __name__ == "__main__":
    main()
