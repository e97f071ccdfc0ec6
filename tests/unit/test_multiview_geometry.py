"""F, Sampson distance, Bougnoux, degeneracy, triangulation and ESSAC on synthetic 3D arms."""

import cv2
import numpy as np
import pytest

from server.estimation.multiview.essac import essac, limb_jumps, track_jumps
from server.estimation.multiview.focal import bougnoux, essential_cost
from server.estimation.multiview.fundamental import (
    DegenerateCorrespondences,
    eight_point,
    sampson_distance,
    spread_problem,
)
from server.estimation.multiview.rig import Camera, intrinsics, look_at, rotation_y
from server.estimation.multiview.triangulation import triangulate

BONES = np.array([[0, 2], [1, 3], [2, 4], [3, 5]])


def make_rig(f2: float = 707.09, size2: tuple[int, int] = (1204, 1204)) -> tuple[Camera, Camera]:
    """Phone 1 2 m in front at 1.5 m; phone 2 0.7 m to the side, 0.3 m lower, turned 15°."""
    c1 = look_at(
        intrinsics(707.09, 1204, 1204),
        1204,
        1204,
        np.array([0, -1.5, -2.0]),
        np.array([0, -1.3, 0.0]),
    )
    R = rotation_y(np.radians(15.0))
    c2 = Camera(
        K=intrinsics(f2, *size2),
        width=size2[0],
        height=size2[1],
        R=R,
        t=-R @ np.array([0.7, -1.2, -2.0]),
    )
    return c1, c2


def moving_arms(frames: int, rng: np.random.Generator) -> np.ndarray:
    """(T, 6, 3): shoulders (fixed), elbows, wrists of two arms swinging in 3D."""
    shoulders = np.array([[-0.2, -1.4, 0.0], [0.2, -1.4, 0.0]])
    ang = np.cumsum(rng.normal(0, 0.15, (frames, 2, 2, 2)), axis=0)

    def direction(a: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                np.sin(a[..., 0]) * np.cos(a[..., 1]),
                np.cos(a[..., 0]),
                np.sin(a[..., 0]) * np.sin(a[..., 1]),
            ],
            -1,
        )

    elbows = shoulders + 0.3 * direction(ang[:, :, 0])
    wrists = elbows + 0.25 * direction(ang[:, :, 1])
    return np.concatenate([np.broadcast_to(shoulders, (frames, 2, 3)), elbows, wrists], axis=1)


def views(frames=40, noise=0.0, seed=0, **rig):
    rng = np.random.default_rng(seed)
    c1, c2 = make_rig(**rig)
    X = moving_arms(frames, rng)
    p1 = c1.project(X) + rng.normal(0, noise, X.shape[:-1] + (2,))
    p2 = c2.project(X) + rng.normal(0, noise, X.shape[:-1] + (2,))
    return c1, c2, X, p1, p2, rng


def test_eight_point_matches_opencv_and_satisfies_the_constraint():
    _, _, _, p1, p2, _ = views()
    F = eight_point(p1.reshape(-1, 2), p2.reshape(-1, 2))
    ref, _ = cv2.findFundamentalMat(p1.reshape(-1, 2), p2.reshape(-1, 2), cv2.FM_8POINT)
    assert np.allclose(F / F[2, 2], ref / ref[2, 2], rtol=1e-4, atol=1e-9)
    assert sampson_distance(F, p1.reshape(-1, 2), p2.reshape(-1, 2)).max() < 1e-8
    assert abs(np.linalg.det(F)) < 1e-12


def test_sampson_distance_agrees_with_opencv_and_batches():
    _, _, _, p1, p2, rng = views(noise=2.0)
    a, b = p1.reshape(-1, 2), p2.reshape(-1, 2)
    F = eight_point(a, b)
    h = lambda p: np.hstack([p, np.ones((len(p), 1))])  # noqa: E731
    ref = np.array([cv2.sampsonDistance(x1, x2, F) for x1, x2 in zip(h(a), h(b), strict=True)])
    assert np.allclose(sampson_distance(F, a, b) ** 2, ref, rtol=1e-6)
    batch = sampson_distance(np.stack([F, 2 * F]), a, b)
    assert batch.shape == (2, len(a)) and np.allclose(batch[0], batch[1])


def test_bougnoux_is_exact_without_noise_even_for_different_phones():
    c1, c2, _, p1, p2, _ = views(f2=900.0, size2=(1080, 1920))
    F = eight_point(p1.reshape(-1, 2), p2.reshape(-1, 2))
    f1, f2 = bougnoux(F, c1.principal_point, c2.principal_point)
    assert f1 == pytest.approx(707.09, rel=1e-6) and f2 == pytest.approx(900.0, rel=1e-6)
    assert essential_cost(F, f1, f2, c1.principal_point, c2.principal_point) < 1e-9
    assert essential_cost(F, 1.3 * f1, f2, c1.principal_point, c2.principal_point) > 1e-3


def test_spread_problem_flags_a_still_or_flat_person_but_not_a_moving_one():
    c1, c2, X, p1, p2, rng = views(noise=1.0)
    assert spread_problem(p1.reshape(-1, 2), p2.reshape(-1, 2)) is None
    still = np.repeat(X[:1], 40, axis=0).reshape(-1, 3)
    noise = lambda: rng.normal(0, 1.0, (len(still), 2))  # noqa: E731
    assert "barely moves" in spread_problem(c1.project(still) + noise(), c2.project(still) + noise())
    flat = X.reshape(-1, 3).copy()
    flat[:, 2] = 0.0
    assert "plane" in spread_problem(c1.project(flat) + noise(), c2.project(flat) + noise())


def test_triangulation_recovers_points_and_masks_missing_ones():
    c1, c2, X, p1, p2, _ = views()
    p2[3, 1] = np.nan
    Y = triangulate(c1.P, c2.P, p1, p2)
    ok = np.isfinite(Y).all(-1)
    assert not ok[3, 1] and ok.sum() == ok.size - 1
    assert np.abs(Y[ok] - X[ok]).max() < 1e-6


def test_essac_rejects_outliers_and_self_calibrates_exactly_without_noise():
    c1, c2, _, p1, p2, rng = views(f2=900.0, size2=(1080, 1920))
    bad = rng.random(p1.shape[:-1]) < 0.2
    # Vertical shifts: across the (mostly horizontal) epipolar lines, so they are detectable.
    p2[bad] += np.stack([np.zeros(bad.sum()), rng.choice([-1, 1], bad.sum()) * rng.uniform(20, 80, bad.sum())], -1)
    res = essac(p1, p2, c1.principal_point, c2.principal_point, BONES, rng=rng)
    rejected = ~res.inliers
    assert (rejected & bad).sum() / bad.sum() > 0.95  # recall
    assert (rejected & bad).sum() / rejected.sum() > 0.95  # precision
    assert res.f1 == pytest.approx(707.09, rel=0.01) and res.f2 == pytest.approx(900.0, rel=0.01)
    assert res.essential_cost < 1e-2  # the consensus F itself was (nearly) essential
    R_true = c2.R @ c1.R.T
    assert np.degrees(np.linalg.norm(cv2.Rodrigues(res.R @ R_true.T)[0])) < 0.5
    assert sampson_distance(res.F, p1[~bad], p2[~bad]).max() < 0.05


def test_essac_with_known_focals_fits_pose_only_and_reports_degeneracy():
    c1, c2, X, p1, p2, rng = views(noise=1.0)
    res = essac(
        p1,
        p2,
        c1.principal_point,
        c2.principal_point,
        BONES,
        rng=rng,
        known_focals=(707.09, 707.09),
    )
    assert res.f1 == pytest.approx(707.09) and res.f2 == pytest.approx(707.09)
    t_true = c2.t - (c2.R @ c1.R.T) @ c1.t
    assert np.degrees(np.arccos(abs(res.t @ t_true) / np.linalg.norm(t_true))) < 5.0
    still = np.repeat(X[:1], 40, axis=0)
    n = lambda: rng.normal(0, 1.0, still.shape[:-1] + (2,))  # noqa: E731
    with pytest.raises(DegenerateCorrespondences, match="barely moves"):
        essac(c1.project(still) + n(), c2.project(still) + n(), rng=rng)


def test_track_jumps_flag_a_jump_off_the_track_but_not_noise_or_a_bad_neighbour():
    rng = np.random.default_rng(0)
    t = np.arange(40)
    # A wrist waving 80 px at ~0.3 Hz (30 fps); faster motion widens the track's σ (docs).
    track = np.stack([300 + 80 * np.sin(t / 16), 400 + 60 * np.cos(t / 20)], -1)[:, None]  # (T, 1, 2)
    noisy = track + rng.normal(0, 1.0, track.shape)
    assert not track_jumps(noisy)[0].any()
    noisy[20, 0] += [25.0, 0.0]
    jumps, fit = track_jumps(noisy)
    assert np.flatnonzero(jumps[:, 0]).tolist() == [20]
    assert np.linalg.norm(fit[20, 0] - track[20, 0]) < 4.0


def test_limb_jumps_flag_both_ends_of_a_bone_whose_length_jumps():
    rng = np.random.default_rng(1)
    X = np.zeros((30, 3, 3))
    X[:, 1] = rng.normal(0, 0.01, (30, 3)) + [0.3, 0, 0]
    X[:, 2] = X[:, 1] + rng.normal(0, 0.01, (30, 3)) + [0, 0.25, 0]
    X[12, 2] += [0, 0.1, 0]  # the wrist of frame 12 is 10 cm off: the forearm is 40 % longer
    off = limb_jumps(X, np.array([[0, 1], [1, 2]]))
    assert off[12, 1] and off[12, 2] and not off[12, 0]
    assert off.sum() <= 0.1 * off.size  # a 3-robust-σ cut drops a few good frames too: harmless
