"""`taiso detect` end to end on real video clips and an image folder (with a broken image): one
camera or several in one stream, calibration matched by name, frames written as they are done."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import cv2
import pytest

from server.cli import main
from server.commands.detect import rounded
from server.estimation import detector as detector_module
from server.protocol.stream import PersonKeypoints, read_stream

# The shared recordings, ../shared/data next to the repository (TAISO_SHARED_DATA elsewhere, e.g. a worktree).
SHARED = Path(os.environ.get("TAISO_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared/data"))
DATA = SHARED / "pose2sim_multiperson"
VIDEO = DATA / "videos/cam04.mp4"
CALIB = DATA / "calibration/Calib.toml"


@pytest.fixture(scope="module")
def clip() -> list:
    if not VIDEO.is_file():
        pytest.fail(f"test video {VIDEO} is missing (../shared/data)")
    cap = cv2.VideoCapture(str(VIDEO))
    frames = [cap.read()[1] for _ in range(6)]
    cap.release()
    return [cv2.resize(f, (544, 960)) for f in frames]


def test_video_to_stream_with_preview(tmp_path, clip, capsys):
    video = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25, (544, 960))
    for f in clip:
        writer.write(f)
    writer.release()
    out, preview = tmp_path / "clip.jsonl", tmp_path / "preview.mp4"
    assert main(["detect", str(video), "-o", str(out), "--preview", str(preview)]) == 0
    stream = read_stream(out)
    assert not stream.issues
    assert stream.header.fps == 25
    assert (stream.header.cameras[0].width, stream.header.cameras[0].height) == (544, 960)
    assert [f.frame for f in stream.frames] == list(range(6))
    assert all(len(f.people) == 2 for f in stream.frames)
    assert all(len(p.keypoints) == 17 for f in stream.frames for p in f.people)
    cap = cv2.VideoCapture(str(preview))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 6
    ok, first = cap.read()
    assert ok and first.shape == (960, 544, 3)
    assert "6 frames" in capsys.readouterr().out
    assert stream.header.cameras[0].id == "clip"  # the file's name


def test_image_folder_reports_broken_images_and_keeps_frame_numbers(tmp_path, clip, capsys):
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "000.jpg"), clip[0])
    (folder / "001.jpg").write_bytes((folder / "000.jpg").read_bytes()[:3000])  # truncated
    cv2.imwrite(str(folder / "002.png"), clip[2])
    (folder / "003.jpg").write_bytes(b"not an image")
    (folder / "004.png").write_bytes((folder / "002.png").read_bytes()[:100])  # truncated: not the end of the folder
    cv2.imwrite(str(folder / "005.png"), clip[2])
    out = tmp_path / "frames.jsonl"
    assert main(["detect", str(folder), "-o", str(out), "--fps", "10", "--model", "lite"]) == 0
    stream = read_stream(out)
    assert [len(f.people) for f in stream.frames] == [2, 0, 2, 0, 0, 2]
    assert [f.t for f in stream.frames] == [0.0, 0.1, 0.2, pytest.approx(0.3), 0.4, 0.5]
    captured = capsys.readouterr()
    assert "3 unusable frames" in captured.out
    err = captured.err
    assert "001.jpg: the JPEG is truncated" in err and "[frame.truncated_jpeg]" in err
    assert "003.jpg" in err
    assert "004.png: the PNG could not be decoded [frame.corrupt_png]" in err


def test_missing_source_is_a_clear_error(tmp_path):
    with pytest.raises(SystemExit, match="does not exist"):
        main(["detect", str(tmp_path / "nope.mp4"), "-o", str(tmp_path / "x.jsonl")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="no .jpg or .png"):
        main(["detect", str(tmp_path / "empty"), "-o", str(tmp_path / "x.jsonl")])


def write_video(path: Path, frames: list, fps: float = 60) -> Path:
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()
    return path


@pytest.fixture(scope="module")
def full_size() -> dict:
    """Three full-size frames of cameras 1 and 2 (the calibration's size, 1088x1920)."""
    out = {}
    for cam in ("cam01", "cam02"):
        cap = cv2.VideoCapture(str(DATA / f"videos/{cam}.mp4"))
        if not cap.isOpened():
            pytest.fail(f"test video {DATA / 'videos' / cam}.mp4 is missing (../shared/data)")
        out[cam] = [cap.read()[1] for _ in range(3)]
        cap.release()
    return out


def test_several_videos_become_one_stream_with_the_calibration_matched_by_name(tmp_path, full_size, clip, capsys):
    a = write_video(tmp_path / "cam02.mp4", full_size["cam02"])
    b = write_video(tmp_path / "cam01.mp4", full_size["cam01"])
    small = write_video(tmp_path / "cam04.mp4", clip[:2])  # 544x960: not the calibration's size
    out = tmp_path / "four.jsonl"
    assert main(["detect", str(a), str(b), str(small), "--calibration", str(CALIB), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "cam04.mp4 is 544x960 but the calibration's cam_04 is 1088x1920" in captured.err
    assert "8 frames from 3 cameras" in captured.out
    stream = read_stream(out)
    assert [c.id for c in stream.header.cameras] == ["cam02", "cam01", "cam04"]
    assert stream.header.cameras[0].intrinsics.fx == pytest.approx(1673.730, abs=0.001)  # cam_02's K
    assert stream.header.cameras[1].intrinsics.fx == pytest.approx(1681.245, abs=0.001)  # cam_01's K
    assert stream.header.cameras[2].intrinsics is None
    assert set(stream.header.meta["calibration"]) == {"cam01", "cam02"}
    assert stream.header.fps == 60
    # interleaved by frame number, each camera's frames in order
    assert [(f.camera, f.frame) for f in stream.frames[:4]] == [("cam02", 0), ("cam01", 0), ("cam04", 0),
                                                                ("cam02", 1)]  # fmt: skip
    assert [f.t for f in stream.frames if f.camera == "cam01"] == pytest.approx([0, 1 / 60, 2 / 60], abs=1e-6)
    assert all(f.people for f in stream.frames)


def test_camera_names_and_their_count(tmp_path, clip, capsys):
    a = write_video(tmp_path / "one.mp4", clip[:1])
    b = write_video(tmp_path / "two.mp4", clip[:1])
    out = tmp_path / "s.jsonl"
    assert main(["detect", str(a), str(b), "--camera", "left,right", "-o", str(out), "--model", "lite"]) == 0
    assert [c.id for c in read_stream(out).header.cameras] == ["left", "right"]
    with pytest.raises(SystemExit, match="one distinct --camera name per source"):
        main(["detect", str(a), str(b), "--camera", "left", "-o", str(out)])
    with pytest.raises(SystemExit, match="do not match the cameras of"):
        main(["detect", str(a), "--calibration", str(CALIB), "-o", str(out)])


def test_an_unwritable_output_fails_before_any_work(tmp_path, clip, capsys, monkeypatch):
    """The failure a user met: every frame was processed, then a traceback."""
    video = write_video(tmp_path / "clip.mp4", clip[:2])

    def no_detector(*args, **kwargs):
        raise AssertionError("the detector was loaded before the output was checked")

    monkeypatch.setattr(detector_module, "Detector", no_detector)
    assert main(["detect", str(video), "-o", "/nonexistent/x.jsonl"]) == 2
    assert "cannot write /nonexistent/x.jsonl: the folder /nonexistent does not exist" in capsys.readouterr().err
    assert main(["detect", str(video), "-o", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert main(["detect", str(video), "-o", str(video)]) == 2
    assert "would overwrite an input" in capsys.readouterr().err


def test_ctrl_c_keeps_the_frames_written_so_far(tmp_path, clip, capsys, monkeypatch):
    """The failure a user met: Ctrl-C gave a traceback and nothing was written (all frames were
    held in memory). Now every frame line is on disk when it is done."""
    video = write_video(tmp_path / "clip.mp4", clip)
    out = tmp_path / "s.jsonl"
    real_detect = detector_module.Detector.detect
    calls = []

    def detect_then_interrupt(self, frame):
        calls.append(1)
        if len(calls) == 4:
            assert len(out.read_text().splitlines()) == 4  # header + 3 frames, on disk already
            raise KeyboardInterrupt
        return real_detect(self, frame)

    monkeypatch.setattr(detector_module.Detector, "detect", detect_then_interrupt)
    assert main(["detect", str(video), "-o", str(out), "--model", "lite"]) == 130
    assert "interrupted; kept 3 frames" in capsys.readouterr().err
    stream = read_stream(out)
    assert not stream.issues and [f.frame for f in stream.frames] == [0, 1, 2]


def test_coordinates_are_rounded_to_what_the_model_resolves(tmp_path, clip):
    video = write_video(tmp_path / "clip.mp4", clip[:2])
    out = tmp_path / "s.jsonl"
    assert main(["detect", str(video), "-o", str(out), "--model", "lite"]) == 0
    for line in out.read_text().splitlines()[1:]:
        for person in json.loads(line)["people"]:
            for x, y, c in person["keypoints"]:
                assert x is None or (round(x, 1) == x and round(y, 1) == y and round(c, 3) == c)
    assert not any(re.search(r"\d\.\d{4,}", line.split('"people"')[1]) for line in out.read_text().splitlines()[1:])
    person = PersonKeypoints(id=0, keypoints=[[612.123456, 388.98765, 0.987654]] * 17,
                             world=[[0.1234567, -0.2345678, float("nan")]] * 17)  # fmt: skip
    r = rounded(person)
    assert r.keypoints[0] == [612.1, 389.0, 0.988] and r.world[0] == [0.123, -0.235, None]
