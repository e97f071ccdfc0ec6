"""`taiso depth record` (issue 20): the documented recording format, clear errors without a camera."""

from __future__ import annotations

import json

import numpy as np
import pytest

from server.cli import main
from server.estimation.depth.recording import read_frames, read_header
from server.estimation.people.visit import VisitScene


def test_record_a_simulated_visit_writes_the_documented_format(tmp_path, capsys):
    out = tmp_path / "visit"
    assert main(["depth", "record", str(out), "--simulated", "visit", "--frames", "20"]) == 0
    assert "20 frames written" in capsys.readouterr().out
    header = json.loads((out / "header.json").read_text())
    assert header["format"] == "taiso-depth" and header["version"] == 1
    assert header["meta"]["source"] == "simulated:visit"
    intrinsics, fps, _ = read_header(out)
    frames = list(read_frames(out))
    assert len(frames) == 20 and fps == VisitScene().fps
    assert [f.index for f in frames] == list(range(20))
    # the frames are the scene's, pixel for pixel (PNG is lossless)
    expected = next(VisitScene().render())
    assert frames[0].depth_mm.dtype == np.uint16 and np.array_equal(frames[0].depth_mm, expected)
    assert frames[0].depth_mm.shape == (intrinsics.height, intrinsics.width)


def test_record_seconds_and_rerecording_a_recording(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    assert main(["depth", "record", str(first), "--simulated", "raise_sideways", "--seconds", "0.5"]) == 0
    assert len(list(read_frames(first))) == 15  # 30 frames/s
    assert main(["depth", "record", str(second), "--recording", str(first)]) == 0
    assert [f.depth_mm.tobytes() for f in read_frames(second)] == [f.depth_mm.tobytes() for f in read_frames(first)]


def test_record_refuses_an_existing_folder_and_a_bad_recording(tmp_path, capsys):
    (tmp_path / "taken").mkdir()
    assert main(["depth", "record", str(tmp_path / "taken"), "--simulated", "visit", "--frames", "1"]) == 2
    assert "exists already" in capsys.readouterr().err
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "header.json").write_text("{not json")
    assert main(["depth", "record", str(tmp_path / "out"), "--recording", str(tmp_path / "junk")]) == 1
    assert "no readable header.json" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_record_without_a_camera_says_so(tmp_path, capsys):
    status = main(["depth", "record", str(tmp_path / "cam"), "--frames", "1"])
    err = capsys.readouterr().err
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        assert status == 1 and "RealSense driver is not installed" in err
    else:  # the driver is there: no device on this machine
        assert status == 1 and "no RealSense depth camera is connected" in err
    assert not (tmp_path / "cam").exists()


def test_depth_help_lists_its_actions(capsys):
    with pytest.raises(SystemExit):
        main(["depth", "--help"])
    assert "record" in capsys.readouterr().out


def test_the_command_offers_every_generated_exercise():
    from server.commands.depth import MOTIONS
    from server.estimation.depth import synthetic

    assert tuple(synthetic.MOTIONS) == MOTIONS


def test_a_camera_that_stops_sending_ends_with_a_clear_error():
    from server.commands.depth import MISSED_READS, frames_of
    from server.estimation.depth.sources import DepthCameraError

    class Stalling:  # two frames, then nothing (unplugged)
        def __init__(self):
            self.reads = 0

        def read(self, timeout=1.0):
            self.reads += 1
            return "frame" if self.reads <= 2 else None

    camera = Stalling()
    got = []
    with pytest.raises(DepthCameraError, match="stopped sending frames"):
        got.extend(frames_of(camera, None, live=True))
    assert got == ["frame", "frame"] and camera.reads == 2 + MISSED_READS
    assert list(frames_of(Stalling(), None, live=False)) == ["frame", "frame"]  # a recording just ends
