"""IR court camera: the simulator's image, the OpenCV camera, and the frozen/dark monitor."""

import cv2
import numpy as np
import pytest

from server.games.robots.camera import (
    CameraFault,
    Frame,
    FrameHealth,
    OpenCVCamera,
    SimulatedIRCamera,
)
from server.games.robots.world import CourtWorld, Occluder


def one_ball(xy=(1.6, 1.2), vel=(0.0, 0.0)) -> CourtWorld:
    w = CourtWorld(1)
    w.place(0, xy)
    w.vel[0] = vel
    return w


def test_ball_is_a_bright_disc_of_the_right_size_on_a_dark_floor():
    w = one_ball()
    img = SimulatedIRCamera(w).read().image
    assert img.shape == (480, 640) and img.dtype == np.uint8
    cx, cy = 320, 240
    assert img[cy - 3 : cy + 3, cx - 3 : cx + 3].mean() > 150
    assert np.median(img) < 60
    bright = (img > 100).sum()
    assert abs(bright - np.pi * 7.3**2) < 0.3 * np.pi * 7.3**2


def test_motion_blur_stretches_the_ball_along_its_motion():
    img = SimulatedIRCamera(one_ball(vel=(2.0, 0.0))).read().image
    ys, xs = np.nonzero(img > 100)
    assert np.ptp(xs) >= np.ptp(ys) + 2  # 2 m/s over a 1/60 s exposure: ~7 px of trail


def test_a_leg_hides_the_ball():
    w = one_ball()
    w.occluders.append(Occluder(center=np.array([1.6, 1.2])))
    img = SimulatedIRCamera(w).read().image
    assert (img > 140).sum() < 5


def test_faults_freeze_and_darken_the_picture():
    w = one_ball()
    cam = SimulatedIRCamera(w)
    first = cam.read().image
    cam.fault = CameraFault.FROZEN
    w.step(0.1)
    assert np.array_equal(cam.read().image, first)
    cam.fault = CameraFault.DARK
    assert cam.read().image.max() < 40


def test_frame_health_flags_frozen_and_dark_and_clears_again():
    w = one_ball()
    cam = SimulatedIRCamera(w)
    health = FrameHealth(frozen_frames=3)
    assert health.check(cam.read()) is None
    cam.fault = CameraFault.FROZEN
    results = [health.check(cam.read()) for _ in range(4)]
    assert results[:2] == [None, None] and results[-1] == CameraFault.FROZEN
    cam.fault = CameraFault.DARK
    assert health.check(cam.read()) == CameraFault.DARK
    cam.fault = CameraFault.NONE
    assert health.check(cam.read()) is None
    assert health.check(None) == CameraFault.FROZEN


def test_opencv_camera_reads_a_video_file_as_grey_frames(tmp_path):
    path = str(tmp_path / "court.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
    cam = SimulatedIRCamera(one_ball())
    for _ in range(3):
        writer.write(cv2.cvtColor(cam.read().image, cv2.COLOR_GRAY2BGR))
    writer.release()
    video = OpenCVCamera(path)
    frames = [video.read() for _ in range(4)]
    video.close()
    assert all(isinstance(f, Frame) for f in frames[:3]) and frames[3] is None
    assert frames[0].image.shape == (480, 640) and frames[0].image.ndim == 2
    assert frames[0].image[240, 320] > 150


def test_opencv_camera_that_cannot_open_says_so(tmp_path):
    with pytest.raises(OSError, match="could not be opened"):
        OpenCVCamera(str(tmp_path / "missing.avi"))
