"""Depth-camera skeleton benchmark (issue 20): GNG-U + PSO on generated depth scenes.

Run: .venv/bin/python bench/depth_skeleton.py [--quick]
Scenes (server/estimation/depth/synthetic.py): a capsule body, three sizes with their own limb
proportions, doing five arm motions in front of a 320x240 Kinect-class camera with sensor noise,
lost pixels and a room behind. Every variant fits the same frames after the same T-pose; errors are
the four arm joints (elbows, wrists) in centimetres over every tracked frame after calibration.
Variants: ours (default), ablations of our changes to the thesis's fitness and swarm size, and the
baseline "points": the same fit on 300 raw foreground points per frame, no GNG. Every variant's
lengths come from the same T-pose fit on raw points (pipeline.calibration_points).
Speed: process CPU time of the whole per-frame path (foreground mask, point cloud, GNG-U or the
sampling, PSO; not the renderer) on one thread (NUMBA/OMP/OPENBLAS threads = 1, set here), so the
figure is frames/s per core even on a shared machine.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the figure is frames/s per core

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from server.estimation.depth.body import ARM_JOINTS, JOINTS, BodyShape, arm_angles, joints  # noqa: E402
from server.estimation.depth.foreground import Foreground  # noqa: E402
from server.estimation.depth.frames import point_cloud  # noqa: E402
from server.estimation.depth.gng import GNGU  # noqa: E402
from server.estimation.depth.pipeline import TPOSE_FRAMES, calibration_points  # noqa: E402
from server.estimation.depth.skeleton import SkeletonConfig, SkeletonFitter  # noqa: E402
from server.estimation.depth.synthetic import MOTIONS, DepthScene  # noqa: E402

SHAPES = {
    "small": replace(BodyShape().scaled(0.85), l2=0.85 * 0.24 * 0.9),  # a shorter forearm than the priors
    "medium": BodyShape(),
    "tall": replace(BodyShape().scaled(1.1), l1=1.1 * 0.29 * 1.08),
}
VARIANTS = {
    "ours": SkeletonConfig(),
    "axis distance (as printed)": SkeletonConfig(surface=False),
    "no coverage term": SkeletonConfig(coverage=0.0),
    "bigger swarm (24 particles x 25 iterations)": SkeletonConfig(particles=24, iterations=25),
    "points, no GNG (baseline)": SkeletonConfig(),
    "points, no GNG, bigger swarm": SkeletonConfig(particles=24, iterations=25),
}


def run_scene(scene: DepthScene, config: SkeletonConfig, raw_points: bool, seed: int):
    """Arm joint errors (cm, (frames, 4)), CPU seconds per tracked frame, and the frame indices."""
    fg = Foreground()
    fg.set_background(scene.background())
    gng, fitter = GNGU(seed=seed), SkeletonFitter(config=config, seed=seed)
    rng = np.random.default_rng(seed)
    errors, cpu, index = [], [], []
    for frame, q in scene.render():
        t0 = time.thread_time()
        pts = point_cloud(frame.depth_mm, frame.intrinsics, fg.mask(frame.depth_mm))
        if raw_points:
            nodes = pts[rng.choice(len(pts), min(300, len(pts)), replace=False)]
            weights = np.ones(len(nodes))
        else:
            gng.fit(pts)
            nodes, weights, _ = gng.nodes()
        if frame.index == TPOSE_FRAMES:
            sample = calibration_points(pts, rng)
            fitter.calibrate(sample, np.ones(len(sample)))
            continue
        if frame.index > TPOSE_FRAMES:
            qq, root = fitter.fit(nodes, weights)
            cpu.append(time.thread_time() - t0)
            if frame.index >= scene.tpose_frames:
                truth = joints(scene.shape, q, np.asarray(scene.root))
                est = joints(fitter.shape, qq, root)
                errors.append(np.linalg.norm(est[list(ARM_JOINTS)] - truth[list(ARM_JOINTS)], axis=1))
                index.append(frame.index)
                assert arm_angles(qq).shape == (2, 4)
    return np.array(errors) * 100, np.array(cpu), index


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one size, two motions, 60 frames")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--main", action="store_true", help="only ours and the baseline (the ablations take long)")
    args = ap.parse_args()
    shapes = {"medium": SHAPES["medium"]} if args.quick else SHAPES
    motions = list(MOTIONS)[:2] if args.quick else list(MOTIONS)
    frames = 60 if args.quick else 110
    print("## Arm joint error (elbows and wrists), cm, every tracked frame after the T-pose; CPU ms a frame")
    print(
        "| variant | median | p95 | worst | worst joint, scene, frame | CPU ms median / p95 / worst "
        "| frames/s per core | error ÷ baseline | speed × baseline |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    rows = {}
    variants = {k: v for k, v in VARIANTS.items() if not args.main or k in ("ours", "points, no GNG (baseline)")}
    for name, config in variants.items():
        all_err, all_cpu, worst = [], [], (0.0, "")
        for sname, shape in shapes.items():
            for motion in motions:
                for seed in range(args.seeds):
                    scene = DepthScene(motion=motion, shape=shape, frames=frames, seed=seed)
                    err, cpu, index = run_scene(scene, config, name.startswith("points"), seed)
                    all_err.append(err.ravel())
                    all_cpu.append(cpu)
                    f, j = np.unravel_index(int(err.argmax()), err.shape)
                    if err[f, j] > worst[0]:
                        worst = (float(err[f, j]), f"{JOINTS[ARM_JOINTS[j]]}, {sname}/{motion}, {index[f]}")
        rows[name] = (np.concatenate(all_err), np.concatenate(all_cpu) * 1000, worst)
    base_err, base_cpu, _ = rows["points, no GNG (baseline)"]
    for name, (e, ms, worst) in rows.items():
        print(
            f"| {name} | {np.median(e):.1f} | {np.percentile(e, 95):.1f} | {worst[0]:.1f} | {worst[1]} | "
            f"{np.median(ms):.1f} / {np.percentile(ms, 95):.1f} / {ms.max():.1f} | {1000 / np.median(ms):.0f} | "
            f"{np.median(e) / np.median(base_err):.2f} | {np.median(base_cpu) / np.median(ms):.2f} |"
        )
    print(
        "\nTarget (issue 20): median ≤ 5 cm for the arms; ≥ 30 frames/s per core at 320x240 "
        "(frames/s per core = 1000 / the median CPU ms of foreground, point cloud, GNG-U and the fit)."
    )


if __name__ == "__main__":
    main()
