"""Clock offset, resampling, person association and the bad-input checks."""

import numpy as np

from server.estimation import synthetic as S
from server.estimation.multiview import checks
from server.estimation.multiview.correspondences import (
    CameraTrack,
    associate,
    camera_tracks,
    estimate_offset,
    gather,
    resample,
)
from server.estimation.multiview.estimate import _fundamental
from server.estimation.multiview.rig import Camera
from server.estimation.multiview.two_view import TwoViewGeometry
from server.estimation.templates import load_template
from server.protocol.stream import Stream


def rig():
    cams = [S.Camera(), S.second_view(15.0)]
    lower = S.Camera(id="cam1", rotation=cams[1].rotation, translation=cams[1].translation + [0, 0.3, 0])
    cams = [cams[0], lower]
    mv = [Camera(K=c.matrix, width=c.width, height=c.height, R=c.rotation, t=c.translation) for c in cams]
    return cams, _fundamental(TwoViewGeometry.from_cameras(*mv))


def tracks(people=1, noise=1.0, frames=None, seed=0):
    cams, F = rig()
    angles = load_template("pose2").angles[:frames]
    rendered = [
        S.render(
            angles,
            cams,
            position=(0.8 * i - 0.4 * (people - 1), 0.0, 2.0),
            noise_px=noise,
            seed=seed + i,
        )
        for i in range(people)
    ]
    header, lines = S.to_stream(rendered, cams)
    tr = camera_tracks(Stream(header, lines, []))
    return tr["cam0"], tr["cam1"], F


def test_offset_between_phone_clocks_is_found_to_a_few_ms():
    a, b, _ = tracks(noise=1.0)
    rng = np.random.default_rng(5)
    keep = rng.random(len(b.times)) > 0.2  # camera 2 drops a fifth of its frames
    jitter = rng.uniform(-0.003, 0.003, keep.sum())  # and stamps them with a few ms of jitter
    b = CameraTrack(b.camera, b.times[keep] + 0.137 + jitter, b.frames[keep], b.keypoints[keep])
    delta, corr = estimate_offset(a, b)
    assert corr > 0.8
    assert abs(delta - 0.137) < 0.012  # a third of a frame at 30 fps


def test_resample_interpolates_linear_motion_and_masks_gaps():
    kp = np.zeros((4, 1, 17, 2))
    kp[..., 0] = np.array([0.0, 10.0, 20.0, 60.0])[:, None, None]
    track = CameraTrack("c", np.array([0.0, 0.1, 0.2, 0.6]), np.arange(4), kp)
    out = resample(track, np.array([0.05, 0.15, 0.4, 0.7]), max_gap=0.15)
    assert np.allclose(out[:2, 0, 0, 0], [5.0, 15.0])
    assert np.isnan(out[2:]).all()  # a 0.4 s hole, then past the end


def test_people_are_matched_across_views_by_epipolar_distance():
    a, b, F = tracks(people=2, frames=30)
    flipped = b.keypoints[:, ::-1]  # camera 2 lists the people in the other order
    match = associate(F, a.keypoints, flipped, gate=10.0)
    assert (match == [1, 0]).all()
    assert np.allclose(gather(flipped, match), b.keypoints, equal_nan=True)


def test_frozen_camera_and_foreign_resolution_are_detected():
    a, _, _ = tracks(frames=60)
    kp = a.keypoints.copy()
    kp[20:35] = kp[19]
    frozen = checks.frozen_frames(CameraTrack("c", a.times, a.frames, kp))
    assert frozen[20:35].all() and not frozen[:20].any() and not frozen[35:].any()
    assert checks.outside_share(a, 1204, 1204) == 0.0
    assert checks.outside_share(a, 640, 360) > 0.5  # keypoints measured in a bigger image


def test_swapped_camera_ids_are_found():
    a, b, F = tracks(frames=60)
    p1, p2 = a.keypoints.copy(), b.keypoints.copy()
    p1[30:45], p2[30:45] = b.keypoints[30:45], a.keypoints[30:45]
    swapped = checks.swapped_frames(F, p1, p2, tau=3.0)
    assert swapped[30:45].all() and swapped.sum() == 15
