"""Four real cameras: the Pose2Sim two-person recording (../shared/data/pose2sim_multiperson,
BSD-3-Clause; docs/multiview.md), its first 30 frames through the detector, the calibration file
and `taiso estimate`. Every camera must be used, and the output must say so per camera."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from server import models
from server.cli import main
from server.estimation.detector import Detector
from server.estimation.importers.calibration_toml import read_calibration
from server.estimation.multiview.focal import plausible_focals
from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    PersonKeypoints,
    StreamHeader,
    write_stream,
)

# ../shared/data next to the repository, or TAISO_SHARED_DATA (a worktree elsewhere)
SHARED = os.environ.get("TAISO_SHARED_DATA") or Path(__file__).resolve().parents[2].parent / "shared" / "data"
DATA = Path(SHARED) / "pose2sim_multiperson"
CALIB = DATA / "calibration" / "Calib.toml"
FRAMES = 30


@pytest.fixture(scope="module")
def stream_file(tmp_path_factory) -> Path:
    """A four-camera keypoint stream of the clip, undistorted as `taiso import` would."""
    try:
        models.model_path(models.DETECTOR_FILE)
    except models.ModelsMissing as exc:
        pytest.fail(f"{exc} (scripts/setup builds them)")
    if not CALIB.is_file():
        pytest.fail(f"test data {DATA} is missing (../shared/data)")
    cams = read_calibration(CALIB)
    lines = []
    for index, cam in enumerate(cams, start=1):
        cap = cv2.VideoCapture(str(DATA / "videos" / f"cam0{index}.mp4"))
        detector = Detector(max_people=2)
        for frame in range(FRAMES):
            ok, image = cap.read()
            assert ok, f"cam0{index}.mp4 has fewer than {FRAMES} frames"
            people = []
            for person in detector.detect(image):
                kp = person.keypoints
                xy = cam.undistort(kp[:, :2])
                people.append(PersonKeypoints(id=person.id, keypoints=np.concatenate([xy, kp[:, 2:]], -1).tolist()))
            lines.append(FrameLine(camera=cam.name, t=frame / 60.0, frame=frame, people=people))
        cap.release()
    lines.sort(key=lambda f: (f.frame, f.camera))
    info = [CameraInfo(id=c.name, width=c.camera.width, height=c.camera.height) for c in cams]
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=60.0, cameras=info, meta={})
    path = tmp_path_factory.mktemp("real") / "four.jsonl"
    write_stream(path, header, lines)
    return path


def test_taiso_estimate_uses_all_four_real_cameras(stream_file, tmp_path, capsys):
    out = tmp_path / "out.jsonl"
    argv = ["estimate", str(stream_file), "--calibration", str(CALIB), "-o", str(out), "--agents", "30",
            "--iterations", "40"]  # fmt: skip
    assert main(argv) == 0
    err = capsys.readouterr().err
    for cam in ("cam_01", "cam_02", "cam_03", "cam_04"):
        assert f"camera_status: camera {cam}: " in err
    assert "left out" not in err
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(records) == 2 * FRAMES  # two people in the reference camera, every frame
    views = [set(r["views"]) for r in records]
    # cam_03 sees one of the two people (from behind): that person is seen by all four.
    assert sum(v == {"cam_01", "cam_02", "cam_03", "cam_04"} for v in views) >= FRAMES - 2
    assert all({"cam_01", "cam_02", "cam_04"} <= v for v in views)
    assert all(r["units"] == "m" and r["status"] == "tracking" for r in records)
    # Metric arms from four views: adult upper arms and forearms, each nearly rigid.
    for person in (0, 1):
        names = [f"{s}_{j}" for s in ("left", "right") for j in ("shoulder", "elbow", "wrist")]
        joints = np.array([[r["joints3d"][n] for n in names] for r in records if r["person"] == person])
        arms = joints.reshape(len(joints), 2, 3, 3)
        bones = np.linalg.norm(np.diff(arms, axis=2), axis=-1)  # (T, side, [upper arm, forearm])
        assert np.all((np.median(bones, 0) > 0.15) & (np.median(bones, 0) < 0.45)), np.median(bones, 0)
        assert np.median(np.abs(bones / np.median(bones, 0) - 1)) < 0.1


def test_a_calibration_that_does_not_parse_falls_back_with_four_cameras(stream_file, tmp_path, capsys):
    bad = tmp_path / "calib.toml"
    bad.write_text(CALIB.read_text().replace("1681.598388671875", '"x"'))
    argv = ["estimate", str(stream_file), "--calibration", str(bad), "-o", str(tmp_path / "o.jsonl"),
            "--agents", "20", "--iterations", "10"]  # fmt: skip
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "[cam_03] `matrix` is not a list of numbers; falling back to self-calibration" in err
    # Self-calibration from 0.5 s of slow motion is tried pair by pair; every camera reports its status.
    assert err.count("camera_status:") == 4
    assert len((tmp_path / "o.jsonl").read_text().splitlines()) == 2 * FRAMES


def test_self_calibrating_the_real_cameras_accepts_no_implausible_focal_length(stream_file, tmp_path, capsys):
    """Before: 8683 px (3.9x the image diagonal; true 1682) and 727 px accepted on this clip's 100
    frames, two cameras left out. Now a focal length outside 0.3-3x the diagonal is rejected."""
    argv = ["estimate", str(stream_file), "-o", str(tmp_path / "o.jsonl"), "--agents", "20", "--iterations", "10"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    calibrated = "\n".join(line for line in err.splitlines() if "self_calibrated:" in line)
    focals = [float(f) for f in re.findall(r"f[12] = (\d+) px", calibrated)]
    low, high = plausible_focals(1088, 1920)
    assert all(low <= f <= high for f in focals), err
    assert "person 0 of camera cam_01 (seen longest and largest" in err
    assert "metric scale of the self-calibrated cameras from body-proportion priors" in err or not focals
    assert err.count("camera_status:") == 4


def test_two_real_phones_without_calibration_still_give_3d(stream_file, tmp_path, capsys):
    """A centre's set-up: two cameras, no calibration file, no declared focal lengths. On cam_01
    and cam_02 of this clip the focal lengths came out 9600 and 7291 px (implausible), one field of
    view for both as well, and cam_02 gave no 3D. Now Taiso falls back to a typical phone's focal
    length (the focal prior's centre) and says so; with it the arm angles are within a few degrees
    of the calibration file's (docs/multiview.md)."""
    header, *lines = stream_file.read_text().splitlines()
    head = json.loads(header)
    kept = ("cam_01", "cam_02")
    head["cameras"] = [c for c in head["cameras"] if c["id"] in kept]
    two = tmp_path / "two.jsonl"
    two.write_text("\n".join([json.dumps(head), *(x for x in lines if json.loads(x)["camera"] in kept)]))
    argv = ["estimate", str(two), "-o", str(tmp_path / "o.jsonl"), "--agents", "20", "--iterations", "10"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "camera_status: camera cam_02: correction and 3D" in err, err
    if "focal_implausible:" in err:
        assert "a typical phone's focal length" in err, err
