"""Three and four cameras: majority-vote correction, N-view triangulation, every camera used,
drop-outs, cameras that never calibrate, and the bad inputs of two cameras with more of them."""

import numpy as np
import pytest

from server.estimation import synthetic as S
from server.estimation.keypoints import ARM_JOINTS
from server.estimation.multiview import MultiviewConfig, MultiviewIssue, MultiviewRecord, estimate_multiview
from server.estimation.multiview.correction import correct_views
from server.estimation.multiview.rig import Camera
from server.estimation.multiview.triangulation import triangulate_views
from server.estimation.multiview.views import ViewSet
from server.estimation.optimisers import SSGAConfig
from server.estimation.templates import load_template
from server.protocol.stream import CameraInfo, Stream

ARM = S.Body().arm_length
LAYOUT = ((15.0, 0.3), (-20.0, 0.1), (35.0, -0.2))  # yaw (degrees) and height offset (m) of cameras 2-4


def cameras(n):
    out = [S.Camera()]
    for i, (yaw, dy) in enumerate(LAYOUT[: n - 1], start=1):
        side = S.second_view(yaw)
        out.append(S.Camera(id=f"cam{i}", rotation=side.rotation, translation=side.translation + [0, dy, 0]))
    return out


def mv_cameras(cams):
    return [Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams]


def session(n, frames=90, noise=1.0, outliers=0.1, seed=0, pose="pose2"):
    cams = cameras(n)
    rendered = S.render(load_template(pose).angles[:frames], cams, noise_px=noise, outlier_rate=outliers, seed=seed)
    header, lines = S.to_stream([rendered], cams)
    return Stream(header, lines, []), rendered, cams


def run(stream, calibration=None, **kw):
    cfg = MultiviewConfig(ssga=kw.pop("ssga", None), offset=kw.pop("offset", 0.0), body=S.Body().measures(), **kw)
    items = list(estimate_multiview(stream, cfg, calibration))
    records = [i for i in items if isinstance(i, MultiviewRecord)]
    issues = [i for i in items if isinstance(i, MultiviewIssue)]
    return records, issues


def status(issues):
    return {i.camera: i.status for i in issues if i.code == "camera_status"}


def arm_error(records, rendered, frames=None):
    rows = [r for r in records if r.points3d is not None and (frames is None or r.frame in frames)]
    est = np.array([r.points3d[ARM_JOINTS][:, 1:] for r in rows])
    truth = rendered.arms_world[[r.frame for r in rows]][:, :, 1:]
    return float(np.nanmedian(np.linalg.norm(est - truth, axis=-1))) / ARM


def test_triangulation_uses_every_view_that_sees_the_point():
    cams = mv_cameras(cameras(4))
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.5, 0.5, (30, 3)) + [0.0, 0.0, 2.0]
    x = np.stack([c.project(X) for c in cams])
    assert np.abs(triangulate_views(np.stack([c.P for c in cams]), x) - X).max() < 1e-9
    x[2:, :10] = np.nan  # seen by two views: still exact
    x[1:, 10:15] = np.nan  # seen by one view: unknown
    Y = triangulate_views(np.stack([c.P for c in cams]), x)
    assert np.abs(Y[:10] - X[:10]).max() < 1e-9 and np.isnan(Y[10:15]).all()
    assert np.abs(Y[15:] - X[15:]).max() < 1e-9


def test_with_three_views_the_point_that_fails_against_the_others_is_replaced():
    """Two views cannot tell which of a bad pair is wrong without the predictions; with three,
    the wrong point fails against both others and the right ones pass against each other."""
    cams = mv_cameras(cameras(3))
    views = ViewSet(tuple(c.K for c in cams), tuple(c.R for c in cams), tuple(c.t for c in cams))
    angles = load_template("pose2").angles[:40]
    clean = S.render(angles, cameras(3)).clean  # (3, T, 17, 2)
    bad = clean.copy()
    bad[1, 20, 9] += [0.0, 60.0]  # one confident mistake in view 1
    bad[2, 30, 7] += [45.0, -30.0]  # and one in view 2
    pairs = [(0, 1), (0, 2), (1, 2)]
    fixed = correct_views(bad, {p: views.fundamental(*p) for p in pairs}, dict.fromkeys(pairs, 2.0))
    assert fixed.replaced[1, 20, 9] and fixed.replaced[2, 30, 7]
    assert fixed.replaced.sum() == 2
    assert np.linalg.norm(fixed.points[1, 20, 9] - clean[1, 20, 9]) < 3.0


@pytest.mark.parametrize("n", [3, 4])
def test_every_camera_is_self_calibrated_and_used(n):
    stream, rendered, _ = session(n)
    records, issues = run(stream, ssga=SSGAConfig(agents=40, iterations=80))
    assert status(issues) == {f"cam{i}": "3d" for i in range(n)}
    assert sum(i.code == "self_calibrated" for i in issues) == n - 1
    assert all(r.views == tuple(f"cam{i}" for i in range(n)) for r in records)
    assert all(r.keypoints.shape == (n, 17, 2) for r in records)
    assert arm_error(records, rendered) < 0.05
    assert all(np.isfinite(r.angles).all() for r in records[5:])


def test_four_calibrated_cameras_beat_two_when_keypoints_are_bad():
    """σ = 2 px and 20 % outliers with the true cameras: the majority vote and four-view
    triangulation leave a smaller error than one pair."""
    errors = {}
    for n in (2, 4):
        stream, rendered, cams = session(n, noise=2.0, outliers=0.2, seed=3)
        calib = dict(zip((c.id for c in cams), mv_cameras(cams), strict=True))
        records, _ = run(stream, calib)
        errors[n] = arm_error(records, rendered)
    assert errors[4] < 0.75 * errors[2], errors


def test_a_camera_that_drops_out_is_left_out_there_and_counts_again_when_it_returns():
    stream, rendered, _ = session(3)
    stream.frames = [f for f in stream.frames if not (f.camera == "cam2" and 40 <= f.frame < 60)]
    records, _ = run(stream, ssga=SSGAConfig(agents=40, iterations=80))
    by_frame = {r.frame: r for r in records}
    assert all(by_frame[k].views == ("cam0", "cam1") for k in range(41, 59))
    assert all(by_frame[k].views == ("cam0", "cam1", "cam2") for k in range(62, 90))
    assert all(by_frame[k].points3d is not None for k in range(90))
    assert arm_error(records, rendered, range(41, 59)) < 0.05


def test_a_camera_that_never_calibrates_is_reported_and_left_out():
    stream, rendered, _ = session(3)
    stream.frames = [f for f in stream.frames if not (f.camera == "cam2" and f.frame >= 10)]  # 10 frames only
    records, issues = run(stream)
    assert status(issues) == {"cam0": "3d", "cam1": "3d", "cam2": "left_out"}
    assert any(i.code == "not_calibrated" and i.camera == "cam2" for i in issues)
    assert all(r.views == ("cam0", "cam1") for r in records)
    assert arm_error(records, rendered) < 0.05


def test_bad_inputs_with_four_cameras():
    """A frozen camera, one in another resolution and two swapped ids in one stream."""
    stream, rendered, _ = session(4, outliers=0.05)
    frozen = next(f for f in stream.frames if f.camera == "cam3" and f.frame == 49)
    for f in stream.frames:
        if f.camera == "cam3" and 50 <= f.frame < 65:
            f.people = frozen.people
        if 70 <= f.frame < 80 and f.camera in ("cam0", "cam2"):
            f.camera = "cam2" if f.camera == "cam0" else "cam0"
    cams = stream.header.cameras
    stream.header = stream.header.model_copy(
        update={"cameras": [*cams[:1], CameraInfo(id="cam1", width=640, height=360), *cams[2:]]}
    )
    records, issues = run(stream)
    codes = {(i.code, i.camera) for i in issues}
    assert {("camera_frozen", "cam3"), ("resolution_mismatch", "cam1"), ("cameras_swapped", "cam2")} <= codes
    assert status(issues) == {"cam0": "3d", "cam1": "correction", "cam2": "3d", "cam3": "3d"}
    by_frame = {r.frame: r for r in records}
    assert all("cam3" not in by_frame[k].views for k in range(52, 63))
    assert all(by_frame[k].views == ("cam0", "cam1", "cam2", "cam3") for k in range(66, 90))
    assert arm_error(records, rendered, range(70, 80)) < 0.05


def test_a_calibration_without_one_camera_self_calibrates_that_camera_only():
    stream, rendered, cams = session(3)
    calib = dict(zip(("cam0", "cam1"), mv_cameras(cams)[:2], strict=True))
    records, issues = run(stream, calib)
    assert [i.camera for i in issues if i.code == "calibration_mismatch"] == ["cam2"]
    assert [i.camera for i in issues if i.code == "self_calibrated"] == ["cam2"]
    assert status(issues) == {"cam0": "3d", "cam1": "3d", "cam2": "3d"}
    assert arm_error(records, rendered) < 0.03


def test_the_limb_length_check_tells_a_wrong_pose_from_the_right_one():
    """The check behind `geometry_unreliable` for a self-calibrated pair: the same keypoints
    triangulated with the true pose keep the limbs rigid, with a pose turned 20° they do not."""
    from server.estimation.multiview.estimate import MAX_BONE_SPREAD, _bone_spread
    from server.estimation.multiview.two_view import TwoViewGeometry

    cams = mv_cameras(cameras(2))
    clean = S.render(load_template("pose2").angles[:60], cameras(2), noise_px=1.0, seed=0).keypoints[..., :2]
    right = TwoViewGeometry.from_cameras(*cams)
    wrong = TwoViewGeometry(right.K1, right.K2, right.R @ S.rotation_y(20.0), right.t, metric=True)
    assert _bone_spread(right, clean[0], clean[1]) < 0.05
    assert _bone_spread(wrong, clean[0], clean[1]) > MAX_BONE_SPREAD


def test_joint_refinement_pulls_perturbed_cameras_back():
    """Cameras 2 and 3 turned 1.5° off their true poses: refined together on noisy keypoints of a
    moving person, the turn comes back below 0.5° and the reprojection error to the noise."""
    import cv2

    from server.estimation.multiview.two_view import ARM_BONES
    from server.estimation.multiview.views import refine, reprojection_errors

    cams = mv_cameras(cameras(3))
    truth = ViewSet(tuple(c.K for c in cams), tuple(c.R @ cams[0].R.T for c in cams),
                    tuple(c.t - c.R @ cams[0].R.T @ cams[0].t for c in cams))  # fmt: skip
    off = ViewSet(truth.K, (truth.R[0], *(S.rotation_y(1.5) @ R for R in truth.R[1:])), truth.t)
    pixels = S.render(load_template("pose2").angles[::3], cameras(3), noise_px=1.0, seed=1).keypoints[..., :2]
    fixed = refine(off, pixels, [1, 2], ARM_BONES)

    def turn(a, b):
        return np.degrees(np.linalg.norm(cv2.Rodrigues(a @ b.T)[0]))

    assert all(turn(fixed.R[v], truth.R[v]) < 0.5 for v in (1, 2))
    assert np.nanmedian(reprojection_errors(fixed, pixels)) < 1.0 < np.nanmedian(reprojection_errors(off, pixels))


def test_joint_refinement_recovers_focal_lengths_the_pairs_got_wrong():
    """Both focal lengths 40 % too long (990 px against 707, what ESSAC gave in a sixth of the
    bench's two-camera runs, plausible and passing the limb check): refined with the poses on a
    waving person at σ = 2 px, both come back within 3 %. Held fixed, the poses alone fit the
    points almost as well (the two views' perspective barely tells the focal lengths apart, which
    is why the pairs' ESSAC missed them), but not as well."""
    from server.estimation.multiview.two_view import ARM_BONES
    from server.estimation.multiview.views import refine, reprojection_errors

    cams = mv_cameras(cameras(2))
    truth = ViewSet(tuple(c.K for c in cams), tuple(c.R @ cams[0].R.T for c in cams),
                    tuple(c.t - c.R @ cams[0].R.T @ cams[0].t for c in cams))  # fmt: skip
    long = ViewSet(tuple(K + np.diag([0.4 * K[0, 0], 0.4 * K[0, 0], 0.0]) for K in truth.K), truth.R, truth.t)
    pixels = S.render(load_template("pose1").angles[::3], cameras(2), noise_px=2.0, seed=1).keypoints[..., :2]
    fixed = refine(long, pixels, [1], ARM_BONES, free_focals=(0, 1), max_evaluations=60)
    held = refine(long, pixels, [1], ARM_BONES)

    assert all(abs(fixed.K[v][0, 0] / S.THESIS_FOCAL - 1) < 0.03 for v in (0, 1))
    assert all(np.array_equal(fixed.K[v][:, 2], truth.K[v][:, 2]) for v in (0, 1))  # principal points kept
    assert all(np.array_equal(a, b) for a, b in zip(held.K, long.K, strict=True))
    assert np.nanmedian(reprojection_errors(fixed, pixels)) < np.nanmedian(reprojection_errors(held, pixels))


def test_two_non_reference_cameras_that_swap_ids_are_found_and_swapped_back():
    stream, rendered, _ = session(3, outliers=0.05)
    for f in stream.frames:
        if 60 <= f.frame < 75 and f.camera in ("cam1", "cam2"):
            f.camera = "cam2" if f.camera == "cam1" else "cam1"
    records, issues = run(stream)
    swaps = [i for i in issues if i.code == "cameras_swapped"]
    assert len(swaps) == 1 and "frames 60-74" in swaps[0].message and "cam1 and cam2" in swaps[0].message
    assert status(issues) == {"cam0": "3d", "cam1": "3d", "cam2": "3d"}
    by_frame = {r.frame: r for r in records}
    assert all(by_frame[k].views == ("cam0", "cam1", "cam2") for k in range(60, 75))  # not dropped
    assert arm_error(records, rendered, range(60, 75)) < 0.02
