"""`taiso detect` with several calibrated cameras repairs a camera's left/right swap: a known
body projected through the shared recording's calibration (the pose model replaced by those
projections), one camera's labels exchanged in two frames."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from server.cli import main
from server.estimation import detector as detector_module
from server.estimation.importers.calibration_toml import read_calibration
from server.estimation.multiview.sides import mirrored
from server.protocol.stream import PersonKeypoints, read_stream

SHARED = Path(os.environ.get("TAISO_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared/data"))
CALIB = SHARED / "pose2sim_multiperson/calibration/Calib.toml"
CAMERAS = ("cam01", "cam02", "cam03", "cam04")
# COCO-17 joints of a person standing at the world origin (metres, z up), the left arm raised.
BODY = np.array([
    [0.0, -0.08, 1.62], [0.03, -0.06, 1.66], [-0.03, -0.06, 1.66], [0.07, 0.0, 1.64], [-0.07, 0.0, 1.64],
    [0.19, 0.0, 1.42], [-0.19, 0.0, 1.42], [0.22, -0.25, 1.30], [-0.24, 0.02, 1.13], [0.22, -0.50, 1.25],
    [-0.26, 0.0, 0.88], [0.11, 0.0, 0.92], [-0.11, 0.0, 0.92], [0.12, -0.03, 0.48], [-0.12, 0.02, 0.48],
    [0.12, 0.02, 0.05], [-0.12, 0.0, 0.05],
])  # fmt: skip
SWAPPED = {("cam03", 1), ("cam03", 2)}
FRAMES = 4


class Seen:
    def __init__(self, keypoints: np.ndarray):
        self.id, self.keypoints = 0, keypoints

    def to_protocol(self) -> PersonKeypoints:
        return PersonKeypoints(id=0, keypoints=self.keypoints.tolist())


@pytest.fixture
def projections(monkeypatch) -> dict[str, list[np.ndarray]]:
    """The pose model replaced by the body's (distorted) projection in each camera, in the order
    the detectors are made (one per source)."""
    if not CALIB.is_file():
        pytest.fail(f"calibration {CALIB} is missing (../shared/data)")
    cams = {c.name.replace("_", ""): c for c in read_calibration(CALIB)}
    seen = {}
    for name in CAMERAS:
        cal = cams[name]
        frames = []
        for f in range(FRAMES):
            xy = cv2.projectPoints(BODY + [0.02 * f, 0, 0], cv2.Rodrigues(cal.camera.R)[0], cal.camera.t,
                                   cal.camera.K, cal.distortions)[0][:, 0]  # fmt: skip
            kp = np.column_stack([xy, np.full(17, 0.9)])
            frames.append(mirrored(kp) if (name, f) in SWAPPED else kp)
        seen[name] = frames
    made: list[str] = []

    class FakeDetector:
        def __init__(self, **_):
            self.camera, self.frame = CAMERAS[len(made)], 0
            made.append(self.camera)

        def detect(self, _image):
            self.frame += 1
            return [Seen(seen[self.camera][self.frame - 1])]

    monkeypatch.setattr(detector_module, "Detector", FakeDetector)
    return seen


def sources(tmp_path: Path) -> list[str]:
    blank = np.zeros((1920, 1088, 3), np.uint8)
    out = []
    for name in CAMERAS:
        folder = tmp_path / name
        folder.mkdir()
        for f in range(FRAMES):
            cv2.imwrite(str(folder / f"{f:03d}.png"), blank)
        out.append(str(folder))
    return out


def shoulders(stream, camera: str) -> list[float]:
    """x of the left shoulder minus the right one, per frame of the camera."""
    return [f.people[0].keypoints[5][0] - f.people[0].keypoints[6][0] for f in stream.frames if f.camera == camera]


def test_a_swapped_camera_is_repaired_by_the_other_three(tmp_path, projections, capsys):
    out = tmp_path / "s.jsonl"
    assert main(["detect", *sources(tmp_path), "--calibration", str(CALIB), "-o", str(out)]) == 0
    assert "left/right labels exchanged in 2 person-frames" in capsys.readouterr().out
    stream = read_stream(out)
    assert "left_right" in stream.header.meta
    for cam in CAMERAS:  # every camera's frames alike: the true labels
        widths = shoulders(stream, cam)
        truth = projections[cam][0][5, 0] - projections[cam][0][6, 0]
        assert all(np.sign(w) == np.sign(truth) for w in widths), cam


def test_keep_sides_writes_each_cameras_own_labels(tmp_path, projections, capsys):
    out = tmp_path / "s.jsonl"
    assert main(["detect", *sources(tmp_path), "--calibration", str(CALIB), "-o", str(out), "--keep-sides"]) == 0
    assert "left/right" not in capsys.readouterr().out
    widths = shoulders(read_stream(out), "cam03")
    assert np.sign(widths[1]) == np.sign(widths[2]) != np.sign(widths[0]) == np.sign(widths[3])
