"""Monocular estimation benchmark (issue 2): accuracy, baselines, DTW-SSGA, Table 3.6, speed.

Run: .venv/bin/python bench/estimation.py [--quick]
Synthetic thesis poses 1-3 (both arms) rendered by server/estimation/synthetic.py into the SPEC §7
camera, estimated with perspective projection (the camera's intrinsics are known). Errors are
pooled over all frames of the three poses and `--seeds` noise seeds.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import errors, make_case, run, table
from server.estimation.arm_observation import ArmObservation
from server.estimation.dtw import dtw
from server.estimation.kinematics import arm_points
from server.estimation.optimisers import PSO, SSGA, LeastSquaresIK, PSOConfig, SSGAConfig
from server.estimation.templates import THESIS_POSES, load_template

CONDITIONS = [("σ=0", 0.0, 0.0), ("σ=2", 2.0, 0.0), ("σ=5", 5.0, 0.0), ("σ=2, 10% dropped", 2.0, 0.1)]


def pooled(results: list[dict]) -> dict[str, float]:
    keys = results[0].keys()
    return {k: float(np.mean([r[k] for r in results])) for k in keys}


def accuracy(seeds: int) -> None:
    print("\n## Accuracy and baselines (thesis budget: SSGA 300 agents x 900 iterations = 1200 evaluations;")
    print("## PSO 30 particles x 40 rounds = 1200 evaluations; least squares warm-started, <= 100 evaluations)")
    makers = {
        "SSGA": lambda s: SSGA(SSGAConfig(), seed=s),
        "PSO": lambda s: PSO(PSOConfig(), seed=s),
        "least squares": lambda s: LeastSquaresIK(),
    }
    rows = []
    for label, noise, drop in CONDITIONS:
        per = {}
        for name, make in makers.items():
            res = [errors(c, run(c, make(seed))) for pose in THESIS_POSES for seed in range(seeds)
                   for c in [make_case(pose, noise, drop, seed=100 + seed)]]  # fmt: skip
            per[name] = pooled(res)
        base = per["SSGA"]
        for name, e in per.items():
            rows.append([label, name, e["elbow_med"], e["elbow_p95"], e["wrist_med"], e["wrist_p95"], e["mae_deg"],
                         e["dtw"], e["ms_per_frame"], e["wrist_med"] / base["wrist_med"],
                         e["ms_per_frame"] / base["ms_per_frame"]])  # fmt: skip
    print(table(rows, ["condition", "optimiser", "elbow med %", "elbow p95 %", "wrist med %", "wrist p95 %",
                       "θ2-4 MAE °", "DTW vs truth", "ms/frame", "wrist err / SSGA", "time / SSGA"]))  # fmt: skip
    print(
        "Targets: median wrist error <= 3 % of arm length at σ=0, <= 8 % at σ=5; SSGA beats PSO at equal evaluations."
    )


def sampling(seeds: int) -> None:
    print("\n## SSGA vs DTW-SSGA when frames are sampled every k frames (Fig. 3.16 protocol;")
    print("## 300 agents x 300 iterations as in thesis §3.6; σ=2 px; DTW of the estimate against the truth)")
    rows = []
    for every in (1, 3, 5):
        plain, guided = [], []
        for pose in THESIS_POSES:
            for seed in range(seeds):
                case = make_case(pose, 2.0, 0.0, seed=200 + seed)
                cfg = SSGAConfig(agents=300, iterations=300)
                plain.append(errors(case, run(case, SSGA(cfg, seed=seed), every=every), every)["dtw"])
                guided.append(errors(case, run(case, SSGA(cfg, seed=seed), every=every, guided=True), every)["dtw"])
        p, g = float(np.mean(plain)), float(np.mean(guided))
        rows.append([every, p, g, g / p])
    print(table(rows, ["every k frames", "SSGA DTW", "DTW-SSGA DTW", "DTW-SSGA / SSGA"]))
    print("Target: DTW-SSGA beats SSGA (ratio < 1) at k = 3 and 5.")


def dtw_matrix(seeds: int) -> None:
    print("\n## Tables 3.5 and 3.6: DTW of each estimated pose (σ=2 px) against each template")
    runs = np.zeros((seeds, 3, 3))
    for i, pose in enumerate(THESIS_POSES):
        for seed in range(seeds):
            case = make_case(pose, 2.0, 0.0, seed=300 + seed)
            est = run(case, SSGA(SSGAConfig(), seed=seed)).angles
            for j, tpl in enumerate(THESIS_POSES):
                runs[seed, i, j] = dtw(est, load_template(tpl).angles)
    diag = np.stack([runs[:, i, i] for i in range(3)], 1)
    print(table([[f"{diag[:, i].mean():.2f} ± {diag[:, i].std():.2f}" for i in range(3)]], list(THESIS_POSES)))
    print(f"(Table 3.5: mean ± std over {seeds} seeds; thesis 22.15 ± 11.99, 20.28 ± 12.40, 12.96 ± 3.48)")
    mat = runs.mean(0)
    rows = [[f"prediction {p}"] + list(mat[i]) for i, p in enumerate(THESIS_POSES)]
    print(table(rows, ["", *THESIS_POSES]))
    off = mat[~np.eye(3, dtype=bool)]
    ratio = off.min() / np.diag(mat).max()
    print(
        f"separation ratio (smallest off-diagonal / largest diagonal) = {ratio:.2f} (target >= 5; "
        "thesis Table 3.6: 95.06 / 21.20 = 4.48)"
    )


def speed(people: int, repeats: int) -> float:
    """Person-frames per second (both arms) at the thesis budget, people estimated together."""
    rng = np.random.default_rng(0)
    lanes = 2 * people
    side = np.tile([0, 1], people)
    truth = np.stack([rng.uniform([-1, -1, 0.2, 0.2], [1, 1, 2.0, 2.0]) for _ in range(lanes)])
    truth[side == 1, 2:] *= -1
    pts = np.stack([arm_points(truth[i], 106.0, 88.0, ("left", "right")[side[i]]) for i in range(lanes)])
    anchor = np.tile([600.0, 400.0], (lanes, 1))
    obs = ArmObservation.orthographic(pts[:, 1:, :2] + anchor[:, None], np.ones((lanes, 2)),
                                      np.tile([106.0, 88.0], (lanes, 1)), side, anchor)  # fmt: skip
    opt = SSGA(SSGAConfig(), seed=0)
    opt.solve(obs)  # compile and start tracking
    t0 = time.perf_counter()
    for _ in range(repeats):
        opt.solve(obs)
    return people * repeats / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="noise seeds per case (default: 2)")
    ap.add_argument("--only", choices=("accuracy", "sampling", "matrix", "speed"))
    args = ap.parse_args()
    if args.only in (None, "speed"):
        print("## Speed: person-frames/s, both arms, one core (numba, single thread), 300 agents x 900 iterations")
        one, eight = speed(1, 40), speed(8, 10)
        print(table([["1 person", one, one / 500], ["8 people batched", eight, eight / 500]],
                    ["", "person-frames/s", "ratio to target 500"]))  # fmt: skip
    if args.only in (None, "accuracy"):
        accuracy(args.seeds)
    if args.only in (None, "sampling"):
        sampling(args.seeds)
    if args.only in (None, "matrix"):
        dtw_matrix(args.seeds)


if __name__ == "__main__":
    main()
