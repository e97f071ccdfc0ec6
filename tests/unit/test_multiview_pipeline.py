"""estimate_multiview end to end on the synthetic renderer, including every bad input."""

import numpy as np
import pytest

from server.estimation import synthetic as S
from server.estimation.keypoints import ARM_JOINTS
from server.estimation.multiview import (
    MultiviewConfig,
    MultiviewIssue,
    MultiviewRecord,
    estimate_multiview,
)
from server.estimation.multiview.rig import Camera
from server.estimation.optimisers import SSGAConfig
from server.estimation.templates import load_template
from server.protocol.stream import CameraInfo, Stream

ARM = S.Body().arm_length


def cameras():
    side = S.second_view(15.0)
    lower = S.Camera(id="cam1", rotation=side.rotation, translation=side.translation + [0, 0.3, 0])
    return [S.Camera(), lower]


def session(frames=90, noise=1.0, outliers=0.1, angles=None, seed=0):
    cams = cameras()
    angles = load_template("pose2").angles[:frames] if angles is None else angles
    rendered = S.render(angles, cams, noise_px=noise, outlier_rate=outliers, seed=seed)
    header, lines = S.to_stream([rendered], cams)
    return Stream(header, lines, []), rendered, cams


def run(stream, **kw):
    cfg = MultiviewConfig(ssga=kw.pop("ssga", None), body=S.Body().measures(), **kw)
    items = list(estimate_multiview(stream, cfg, **({"calibration": kw} if kw else {})))
    records = [i for i in items if isinstance(i, MultiviewRecord)]
    issues = {i.code: i for i in items if isinstance(i, MultiviewIssue)}
    return records, issues


def arm_error(records, rendered, frames=None):
    """Median elbow/wrist error over the records with 3D, as a share of the arm length."""
    rows = [r for r in records if r.points3d is not None and (frames is None or r.frame in frames)]
    est = np.array([r.points3d[ARM_JOINTS][:, 1:] for r in rows])
    truth = rendered.arms_world[[r.frame for r in rows]][:, :, 1:]
    return float(np.nanmedian(np.linalg.norm(est - truth, axis=-1))) / ARM


def test_two_views_give_3d_and_angles_from_the_ssga_against_both():
    stream, rendered, _ = session(frames=90)
    records, issues = run(stream, ssga=SSGAConfig(agents=60, iterations=150))
    assert "self_calibrated" in issues
    # (the last frame may fall after camera 2's last one once the clock offset is applied)
    assert all(r.views == ("cam0", "cam1") for r in records[5:-1])
    assert arm_error(records, rendered) < 0.05
    truth = load_template("pose2").angles[:90]
    est = np.array([r.angles for r in records])
    # θ2 (forward) and θ3 (sideways) are what one view confuses; two views pin them down.
    assert np.nanmedian(np.abs(est - truth)[10:, :, 1:3]) < 0.15


def test_a_calibration_replaces_self_calibration():
    stream, rendered, cams = session(frames=60, outliers=0.0)
    calib = {c.id: Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams}
    items = list(estimate_multiview(stream, MultiviewConfig(ssga=None), calibration=calib))
    codes = {i.code for i in items if isinstance(i, MultiviewIssue)}
    assert "self_calibrated" not in codes
    assert arm_error([i for i in items if isinstance(i, MultiviewRecord)], rendered) < 0.02


def test_a_phone_that_drops_out_falls_back_to_one_view_and_comes_back():
    stream, rendered, _ = session(frames=90)
    stream.frames = [f for f in stream.frames if not (f.camera == "cam1" and 50 <= f.frame < 70)]
    records, _ = run(stream, ssga=SSGAConfig(agents=40, iterations=80))
    by_frame = {r.frame: r for r in records}
    assert all(by_frame[k].views == ("cam0",) and by_frame[k].points3d is None for k in range(51, 69))
    assert all(np.isfinite(by_frame[k].angles).all() for k in range(51, 69))
    assert all(by_frame[k].views == ("cam0", "cam1") for k in range(72, 90))
    assert arm_error(records, rendered, frames=range(72, 90)) < 0.05


def test_a_frozen_camera_is_reported_and_its_frames_used_as_missing():
    stream, _, _ = session(frames=90)
    frozen = next(f for f in stream.frames if f.camera == "cam1" and f.frame == 49)
    for f in stream.frames:
        if f.camera == "cam1" and 50 <= f.frame < 65:
            f.people = frozen.people
    records, issues = run(stream)
    assert "camera_frozen" in issues and "50" not in issues["camera_frozen"].message
    assert all(r.views == ("cam0",) for r in records if 52 <= r.frame < 63)


def test_a_person_standing_still_is_degenerate_and_reported():
    still = np.repeat(S.T_POSE[None], 60, axis=0)
    stream, _, _ = session(angles=still, outliers=0.0)
    records, issues = run(stream)
    assert "degenerate_motion" in issues and "not_calibrated" in issues
    assert records and all(r.views == ("cam0",) and r.points3d is None for r in records)


def test_keypoints_in_another_resolution_give_correction_without_3d():
    stream, _, _ = session(frames=60)
    cams = stream.header.cameras
    stream.header = stream.header.model_copy(
        update={"cameras": [cams[0], CameraInfo(id="cam1", width=640, height=360)]}
    )
    records, issues = run(stream)
    assert "resolution_mismatch" in issues
    assert "self_calibrated" in issues  # F without the focal lengths still corrects
    assert all(r.points3d is None for r in records)
    assert any(r.views == ("cam0", "cam1") for r in records)


def test_swapped_camera_ids_are_detected_and_undone():
    stream, rendered, _ = session(frames=90, outliers=0.0)
    for f in stream.frames:
        if 60 <= f.frame < 75:
            f.camera = "cam1" if f.camera == "cam0" else "cam0"
    records, issues = run(stream)
    assert "cameras_swapped" in issues
    assert arm_error(records, rendered, frames=range(60, 75)) < 0.05


def test_one_camera_is_reported():
    stream, _, _ = session(frames=20)
    stream.frames = [f for f in stream.frames if f.camera == "cam0"]
    records, issues = run(stream)
    assert not records and "one_camera" in issues


@pytest.mark.parametrize("missing", ["cam1", "nope"])
def test_a_calibration_without_the_stream_cameras_falls_back_to_self_calibration(missing):
    stream, _, cams = session(frames=60)
    c = cams[0]
    calib = {"cam0": Camera(K=c.matrix, width=c.width, height=c.height), missing + "x": None}
    items = list(estimate_multiview(stream, MultiviewConfig(ssga=None), calibration=calib))
    codes = {i.code for i in items if isinstance(i, MultiviewIssue)}
    assert {"calibration_mismatch", "self_calibrated"} <= codes


def test_two_people_listed_differently_by_each_phone_are_matched():
    cams = cameras()
    angles = load_template("pose2").angles
    people = [S.render(angles, cams, position=(x, 0.0, 2.2), noise_px=1.0, outlier_rate=0.1, seed=i)
              for i, x in enumerate((-0.5, 0.5))]  # fmt: skip
    header, lines = S.to_stream(people, cams)
    for f in lines:  # camera 2 sends no ids and lists the people the other way round
        if f.camera == "cam1":
            f.people = [p.model_copy(update={"id": None}) for p in f.people[::-1]]
    records, issues = run(Stream(header, lines, []))
    assert "self_calibrated" in issues
    for p, person in enumerate(people):
        assert arm_error([r for r in records if r.person == p], person) < 0.05


def test_a_wrong_calibration_is_caught_by_the_limb_lengths():
    stream, _, cams = session(frames=90, outliers=0.0)
    turned = cams[1].rotation @ S.rotation_y(20.0)  # the file says the phone points elsewhere
    calib = {
        "cam0": Camera(K=cams[0].matrix, width=1204, height=1204, R=cams[0].rotation, t=cams[0].translation),
        "cam1": Camera(K=cams[1].matrix, width=1204, height=1204, R=turned, t=cams[1].translation),
    }
    items = list(estimate_multiview(stream, MultiviewConfig(ssga=None), calibration=calib))
    codes = {i.code for i in items if isinstance(i, MultiviewIssue)}
    assert "geometry_unreliable" in codes
    assert all(i.points3d is None for i in items if isinstance(i, MultiviewRecord))


def test_keypoints_that_do_not_fit_a_right_calibration_file_are_blamed_not_the_file():
    """cam1's elbows and wrists slide along their epipolar lines (the epipolar fit stays, the depth
    does not): limb lengths vary, cam1 is left out, and the message blames the keypoints, as on the
    real clip where a correct file met a person seen from behind."""
    stream, _, cams = session(frames=90, outliers=0.0)
    P = [c.matrix @ np.hstack([c.rotation, c.translation.reshape(3, 1)]) for c in cams]
    e = P[1] @ np.linalg.svd(P[0])[2][-1]  # cam0's centre seen by cam1
    F = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]]) @ P[1] @ np.linalg.pinv(P[0])
    rng = np.random.default_rng(0)
    by_frame = {f.frame: f for f in stream.frames if f.camera == "cam0"}
    for f in stream.frames:
        if f.camera != "cam1" or f.frame not in by_frame:
            continue
        k0 = np.array(by_frame[f.frame].people[0].keypoints)
        k1 = np.array(f.people[0].keypoints)
        for j in (7, 8, 9, 10):  # elbows, wrists
            line = F @ [*k0[j, :2], 1.0]
            along = np.array([-line[1], line[0]]) / np.hypot(line[0], line[1])
            k1[j, :2] += rng.uniform(-60, 60) * along
        f.people[0] = f.people[0].model_copy(update={"keypoints": k1.tolist()})
    calib = {c.id: Camera(K=c.matrix, width=1204, height=1204, R=c.rotation, t=c.translation) for c in cams}
    items = list(estimate_multiview(stream, MultiviewConfig(ssga=None), calibration=calib))
    issues = [i for i in items if isinstance(i, MultiviewIssue)]
    unreliable = [i.message for i in issues if i.code == "geometry_unreliable"]
    assert len(unreliable) == 1 and "limb lengths" in unreliable[0]
    assert "cam1's keypoints do not fit camera cam0's through the calibration file" in unreliable[0]
    status = [i.message for i in issues if i.code == "camera_status" and "cam1" in i.message]
    assert status == ["camera cam1: left out (its keypoints failed the limb-length check)"]


def test_an_outlier_along_its_epipolar_line_is_caught_by_its_track():
    """The epipolar test cannot see it (it passes the gate); the joint's own track can."""
    from server.estimation.keypoints import JOINT
    from server.estimation.multiview.estimate import _fundamental
    from server.estimation.multiview.two_view import TwoViewGeometry

    cams = cameras()
    rendered = S.render(load_template("pose2").angles[:60], cams, noise_px=1.0, outlier_rate=0.0, seed=0)
    calib = {c.id: Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams}
    F = _fundamental(TwoViewGeometry.from_cameras(calib["cam0"], calib["cam1"]))
    frame, elbow = 30, JOINT["left_elbow"]
    line = F @ np.r_[rendered.keypoints[0, frame, elbow, :2], 1.0]
    along = np.array([-line[1], line[0]]) / np.hypot(line[0], line[1])
    rendered.keypoints[1, frame, elbow, :2] += 30.0 * along
    header, lines = S.to_stream([rendered], cams)
    items = estimate_multiview(Stream(header, lines, []), MultiviewConfig(ssga=None, offset=0.0), calibration=calib)
    rec = next(i for i in items if isinstance(i, MultiviewRecord) and i.frame == frame)
    assert rec.replaced[1, elbow]
    assert np.linalg.norm(rec.keypoints[1, elbow] - rendered.clean[1, frame, elbow]) < 5.0
    assert not rec.replaced[0, elbow]


def _waving(intrinsics: bool):
    """Pose 3 (waving in the frontal plane, nearly planar) after a T-pose, σ = 2 px, no outliers."""
    tpl = load_template("pose3").angles
    cams = [S.Camera(), S.second_view(15.0)]
    rendered = S.render(np.concatenate([S.tpose_lead_in(tpl[0]), tpl]), cams, noise_px=2.0, seed=0)
    header, lines = S.to_stream([rendered], cams)
    if not intrinsics:
        header = header.model_copy(
            update={"cameras": [c.model_copy(update={"intrinsics": None}) for c in header.cameras]}
        )
    return Stream(header, lines, []), rendered


def test_near_planar_waving_calibrates_from_the_plane_homography_when_the_focal_lengths_are_known():
    stream, rendered = _waving(intrinsics=True)
    records, issues = run(stream, offset=0.0)
    assert "near-planar motion" in issues["self_calibrated"].message
    assert arm_error(records, rendered) < 0.05


def test_near_planar_waving_without_focal_lengths_is_reported_degenerate():
    stream, _ = _waving(intrinsics=False)
    records, issues = run(stream, offset=0.0)
    assert "plane" in issues["degenerate_motion"].message and "not_calibrated" in issues
    assert all(r.points3d is None for r in records)  # one view, as reported
