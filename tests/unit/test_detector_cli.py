"""`taiso detect` end to end on a real video clip and an image folder (with a broken image)."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest

from server.cli import main
from server.protocol.stream import read_stream

VIDEO = (
    Path(__file__).resolve().parents[2].parent / "shared/data/pose2sim_multiperson/videos/cam04.mp4"
)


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


def test_image_folder_reports_broken_images_and_keeps_frame_numbers(tmp_path, clip, capsys):
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "000.jpg"), clip[0])
    (folder / "001.jpg").write_bytes((folder / "000.jpg").read_bytes()[:3000])  # truncated
    cv2.imwrite(str(folder / "002.png"), clip[2])
    (folder / "003.jpg").write_bytes(b"not an image")
    out = tmp_path / "frames.jsonl"
    assert main(["detect", str(folder), "-o", str(out), "--fps", "10", "--model", "lite"]) == 0
    stream = read_stream(out)
    assert [len(f.people) for f in stream.frames] == [2, 0, 2, 0]
    assert [f.t for f in stream.frames] == [0.0, 0.1, 0.2, pytest.approx(0.3)]
    assert stream.header.meta["unusable_frames"] == 2
    err = capsys.readouterr().err
    assert "001.jpg: the JPEG is truncated" in err and "[frame.truncated_jpeg]" in err
    assert "003.jpg" in err


def test_missing_source_is_a_clear_error(tmp_path):
    with pytest.raises(SystemExit, match="does not exist"):
        main(["detect", str(tmp_path / "nope.mp4"), "-o", str(tmp_path / "x.jsonl")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="no .jpg or .png"):
        main(["detect", str(tmp_path / "empty"), "-o", str(tmp_path / "x.jsonl")])
