"""How well do two views determine their focal lengths? (issue 16, self-calibration's limit)

An articulated bundle adjustment, the maximum-likelihood fit of the bench's synthetic person:
both focal lengths, camera 1's pose, one length per arm bone over the window (rigid limbs),
per frame each shoulder and the directions of each upper arm and forearm, the other joints
free points, against the reprojection error alone (soft-L1, 2 px). It starts at the TRUE
cameras on the true correspondences (σ = 2 px, no outliers), so where it ends is what the
images hold about the focal lengths, whatever ESSAC's start. Printed per yaw of the second
camera: its focal errors and the wrists' error against DLT with the true calibration in the
same process (the wrists triangulated with the fitted cameras, scaled by the measured limbs,
as `bench/multiview.py --sections none,yaws`). A diagnostic: numerical Jacobian, ~1 min a run.
It uses the thesis rig (707 px on 1204 x 1204, the person 2 m away), not the phones the `yaws`
section now draws; no focal prior (the images' own evidence is the question).

Run: .venv/bin/python bench/selfcal_ml.py [--yaws 15,90] [--seeds 2] [--evaluations 100]
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import table
from bench.multiview import FOCAL, POSES, _quantiles, _rescaled, cameras, pose_angles, rig, varied_body
from server.estimation import synthetic as S
from server.estimation.keypoints import ARM_JOINTS
from server.estimation.multiview.triangulation import bone_lengths
from server.estimation.multiview.two_view import ARM_BONES
from server.estimation.multiview.views import ViewSet

OTHER = np.array([j for j in range(17) if j not in ARM_JOINTS])  # face, hips, legs: free points
USED = np.r_[ARM_JOINTS.ravel(), OTHER]


def _basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(unit d, u, v): two unit vectors orthogonal to each direction of (..., 3) d."""
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    a = np.where(np.abs(d[..., :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    u = np.cross(d, a)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    return d, u, np.cross(d, u)


def articulated_fit(views: ViewSet, pixels: np.ndarray, evaluations: int) -> ViewSet:
    """Both focal lengths and camera 1's pose fitted with the person, pixels (2, T, 17, 2)."""
    X0 = views.triangulate(pixels)  # (T, 17, 3)
    up0 = X0[:, ARM_JOINTS[:, 1]] - X0[:, ARM_JOINTS[:, 0]]
    fore0 = X0[:, ARM_JOINTS[:, 2]] - X0[:, ARM_JOINTS[:, 1]]
    bu, bf = _basis(up0), _basis(fore0)
    lengths0 = np.nanmedian(bone_lengths(X0, ARM_BONES), axis=0)  # upper L/R, fore L/R
    t_count = len(X0)
    per0 = np.concatenate([X0[:, ARM_JOINTS[:, 0]].reshape(t_count, 6), np.zeros((t_count, 8)),
                           X0[:, OTHER].reshape(t_count, -1)], axis=1)  # fmt: skip
    n_cam, n_frame = 11, per0.shape[1]  # rotation, t, 2 log focals, 3 log bone lengths (the 1st: the gauge)
    rvec = cv2.Rodrigues(views.R[1])[0].ravel()
    x0 = np.concatenate([rvec, views.t[1], np.zeros(5), per0.ravel()])

    def unpack(x: np.ndarray) -> tuple[ViewSet, np.ndarray]:
        K = [k.copy() for k in views.K]
        for v in range(2):
            K[v][0, 0] = K[v][1, 1] = views.K[v][0, 0] * np.exp(x[6 + v])
        lengths = lengths0 * np.exp(np.r_[0.0, x[8:11]])
        per = x[n_cam:].reshape(t_count, n_frame)
        a = per[:, 6:14].reshape(t_count, 4, 2)
        up = bu[0] + a[:, :2, :1] * bu[1] + a[:, :2, 1:] * bu[2]
        fore = bf[0] + a[:, 2:, :1] * bf[1] + a[:, 2:, 1:] * bf[2]
        up, fore = (d / np.linalg.norm(d, axis=-1, keepdims=True) for d in (up, fore))
        X = np.zeros((t_count, 17, 3))
        X[:, ARM_JOINTS[:, 0]] = per[:, :6].reshape(t_count, 2, 3)
        X[:, ARM_JOINTS[:, 1]] = X[:, ARM_JOINTS[:, 0]] + lengths[:2, None] * up
        X[:, ARM_JOINTS[:, 2]] = X[:, ARM_JOINTS[:, 1]] + lengths[2:, None] * fore
        X[:, OTHER] = per[:, 14:].reshape(t_count, len(OTHER), 3)
        return ViewSet(tuple(K), (views.R[0], cv2.Rodrigues(x[:3])[0]), (views.t[0], x[3:6])), X

    def residuals(x: np.ndarray) -> np.ndarray:
        vs, X = unpack(x)
        out = []
        for K, R, t, p in zip(vs.K, vs.R, vs.t, pixels, strict=True):
            cam = X[:, USED] @ R.T + t
            out.append(np.nan_to_num((cam @ K.T)[..., :2] / cam[..., 2:3] - p[:, USED]).ravel())
        return np.concatenate(out)

    per_frame = len(USED) * 2
    sparsity = lil_matrix((2 * t_count * per_frame, len(x0)), dtype=int)
    sparsity[:, :n_cam] = 1
    for v in range(2):
        for k in range(t_count):
            rows = slice((v * t_count + k) * per_frame, (v * t_count + k + 1) * per_frame)
            sparsity[rows, n_cam + k * n_frame : n_cam + (k + 1) * n_frame] = 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = least_squares(residuals, x0, jac_sparsity=sparsity, loss="soft_l1", f_scale=2.0,
                            max_nfev=evaluations, x_scale="jac")  # fmt: skip
    return unpack(fit.x)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--yaws", default="15,90", help="second camera's yaws (°)")
    parser.add_argument("--seeds", type=int, default=2, help="runs per pose (each its own noise seed)")
    parser.add_argument("--evaluations", type=int, default=100, help="most cost evaluations of the fit")
    args = parser.parse_args()
    rows = []
    for yaw in (float(v) for v in args.yaws.split(",")):
        cams = cameras(yaw)
        g = rig(cams)
        start = ViewSet((g.K1, g.K2), (np.eye(3), g.R), (np.zeros(3), g.t))
        focal_e, ours, dlt = [], [], []
        for seed in range(args.seeds * len(POSES)):  # one noise draw per run (poses would share a seed's)
            pose = POSES[seed % len(POSES)]
            angles, lead = pose_angles(pose, lead_in=True)
            body = varied_body(1.62, np.random.default_rng(seed))
            r = S.render(angles, cams, body=body, noise_px=2.0, seed=seed)
            window = np.linspace(0, len(angles) - 1, 150).astype(int)  # as the estimator's refinement
            fitted = articulated_fit(start, r.keypoints[:, window, :, :2], args.evaluations)
            focal_e += [abs(K[0, 0] / FOCAL - 1) * 100 for K in fitted.K]
            frames = np.arange(lead, len(angles))
            truth = r.arms_world[frames][:, :, 2]
            wrists = _rescaled(fitted.triangulate(r.keypoints[:, frames, :, :2]), body.measures())
            ours += list(np.linalg.norm(wrists[:, ARM_JOINTS[:, 2]] - truth, axis=-1).ravel())
            base = g.triangulate(r.keypoints[0, frames, :, :2], r.keypoints[1, frames, :, :2])
            dlt += list(np.linalg.norm(base[:, ARM_JOINTS[:, 2]] - truth, axis=-1).ravel())
        f, w, b = _quantiles(focal_e), _quantiles(ours), _quantiles(dlt)
        rows.append([f"{yaw:.0f}°", " / ".join(f"{v:.1f}" for v in f), " / ".join(f"{v * 100:.2f}" for v in b),
                     " / ".join(f"{v * 100:.2f}" for v in w),
                     " / ".join(f"{o / d:.2f}" for o, d in zip(w, b, strict=True))])  # fmt: skip
    print(f"\n## Articulated bundle adjustment started at the true cameras (σ = 2 px, poses 1-3, 1.62 m ±4 % "
          f"limbs, {args.seeds} runs per pose, one seed each; median / p95 / worst)")  # fmt: skip
    print(table(rows, ["yaw", "focal error %", "DLT true wrist cm", "fitted wrist cm", "ratio"]))


if __name__ == "__main__":
    main()
