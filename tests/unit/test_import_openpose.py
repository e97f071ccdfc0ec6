"""OpenPose JSON folders and anipose/Pose2Sim calibration files -> a multi-camera stream."""

import argparse
import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from server.commands import import_cmd
from server.estimation.importers.calibration_toml import (
    CalibrationFileError,
    cameras_by_id,
    parse_calibration,
)
from server.estimation.importers.openpose import LAYOUTS, TO_COCO17, OpenPoseError, import_openpose
from server.estimation.keypoints import ARM_JOINTS, JOINT
from server.estimation.multiview import MultiviewConfig, MultiviewRecord, estimate_multiview
from server.protocol.stream import read_stream

# Two cameras of the Pose2Sim multi-person demo calibration (Pose2Sim, BSD-3-Clause).
CALIB = """
[cam_01]
name = "cam_01"
size = [ 1088.0, 1920.0]
matrix = [ [ 1681.244873046875, 0.0, 532.97369384375], [ 0.0, 1681.075439453125, 948.137390140625], [ 0.0, 0.0, 1.0]]
distortions = [ -0.000721609375, 0.002187234375, 9.5e-06, 1.078125e-05]
rotation = [ 1.6882754799999993, 1.0483220499999997, -0.41955852000000016]
translation = [ 0.3211048899999996, 0.9563320600000009, 2.8907130499999996]
fisheye = false

[cam_02]
name = "cam_02"
size = [ 1088.0, 1920.0]
matrix = [ [ 1673.729614265625, 0.0, 534.494567875], [ 0.0, 1673.79724121875, 963.225891109375], [ 0.0, 0.0, 1.0]]
distortions = [ -0.000747609375, 0.00213728125, 1.51875e-05, 4.546875e-06]
rotation = [ 1.34975875, 1.5963809099999993, -1.1983285799999999]
translation = [ -0.11152829000000017, 0.7766184800000001, 3.0675519599999994]
fisheye = false

[metadata]
adjusted = false
error = 0.0
"""


def write_frames(folder, layout, frames):
    """frames: list of people lists, each person a (17, 3) COCO-17 array (NaN = missing)."""
    folder.mkdir(parents=True)
    for k, people in enumerate(frames):
        out = []
        for person in people:
            flat = np.zeros((len(LAYOUTS[layout]), 3))
            ok = np.isfinite(person).all(-1)
            flat[TO_COCO17[layout][ok]] = person[ok]
            out.append({"person_id": [-1], "pose_keypoints_2d": flat.ravel().tolist()})
        (folder / f"clip_{k:012d}_keypoints.json").write_text(json.dumps({"version": 1.3, "people": out}))


def labelled(frames=3):
    """COCO-17 joints whose x encodes the joint index, so the layout mapping can be checked."""
    kp = np.stack([np.arange(17) * 10.0 + 5, np.arange(17) + 100.0, np.full(17, 0.9)], -1)
    kp[JOINT["left_ankle"]] = np.nan  # not detected
    return [[kp + [k, 0, 0]] for k in range(frames)]


def test_two_folders_become_one_two_camera_stream(tmp_path):
    write_frames(tmp_path / "front", "COCO_18", labelled())
    write_frames(tmp_path / "side_json", "COCO_18", labelled())  # Pose2Sim's folder name: camera "side"
    header, frames, skipped, _ = import_openpose(
        [tmp_path / "front", tmp_path / "side_json"], fps=25.0, size=(1280, 720)
    )
    assert not skipped and [c.id for c in header.cameras] == ["front", "side"]
    assert [(f.camera, f.frame) for f in frames[:3]] == [("front", 0), ("side", 0), ("front", 1)]
    assert frames[2].t == pytest.approx(1 / 25)
    for f in frames:
        kp = f.people[0].keypoints
        assert [kp[j][0] for j in (5, 6, 11)] == [55.0 + f.frame, 65.0 + f.frame, 115.0 + f.frame]
        assert kp[JOINT["left_ankle"]] == [None, None, 0.0]


def test_unreadable_files_are_skipped_with_the_reason_and_bad_folders_refused(tmp_path):
    write_frames(tmp_path / "cam", "BODY_25", labelled())
    (tmp_path / "cam" / "clip_000000000007_keypoints.json").write_text("{not json")
    (tmp_path / "cam" / "clip_000000000008_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 30}]})
    )
    (tmp_path / "cam" / "clip_000000000009_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 31}]})
    )
    with pytest.raises(OpenPoseError, match="BODY_25 has 25 keypoints, but the files have 10"):
        import_openpose([tmp_path / "cam"], 30.0, (640, 480), layout="BODY_25")  # the 30-number file
    (tmp_path / "cam" / "clip_000000000008_keypoints.json").unlink()
    header, frames, skipped, _ = import_openpose([tmp_path / "cam"], 30.0, (640, 480), layout="BODY_25")
    assert len(frames) == 3 and len(skipped) == 2
    assert "not readable JSON" in skipped[0].reason and "not [x, y, c] triples" in skipped[1].reason
    (tmp_path / "empty").mkdir()
    with pytest.raises(OpenPoseError, match="no OpenPose"):
        import_openpose([tmp_path / "empty"], 30.0, (640, 480))
    with pytest.raises(OpenPoseError, match="image size"):
        import_openpose([tmp_path / "cam"], 30.0, layout="BODY_25")
    with pytest.raises(OpenPoseError, match="frame rate.*--fps"):
        import_openpose([tmp_path / "cam"], size=(640, 480), layout="BODY_25")


def test_pose2sim_calibration_parses_and_matches_cameras():
    cams = parse_calibration(CALIB)
    assert [c.name for c in cams] == ["cam_01", "cam_02"]
    cam = cams[0].camera
    assert (cam.width, cam.height) == (1088, 1920) and cam.K[0, 0] == pytest.approx(1681.24, abs=0.01)
    assert np.allclose(cam.R @ cam.R.T, np.eye(3))
    assert set(cameras_by_id(["a", "b"], cams)) == {"a", "b"}
    assert cameras_by_id(["cam_02", "cam_01"], cams)["cam_02"] is cams[1].camera


@pytest.mark.parametrize(("text", "message"), [
    ("[cam_01\nname = 1", "not valid TOML"),
    ("[metadata]\nerror = 0.0", "no camera table"),
    (CALIB.replace("rotation = [ 1.688", "rotation = [ 1.688, 9"), r"\[cam_01\] `rotation` must be"),
    (CALIB.replace('size = [ 1088.0, 1920.0]\nmatrix = [ [ 1681.2', 'matrix = [ [ 1681.2', 1),
     r"\[cam_01\] has no `size`"),
    (CALIB.replace('[ 1673.729614265625,', '[ "a",'), r"\[cam_02\] `matrix` is not"),
])  # fmt: skip
def test_a_calibration_that_does_not_parse_says_where(text, message):
    with pytest.raises(CalibrationFileError, match=message):
        parse_calibration(text)


def run_cli(argv):
    parser = argparse.ArgumentParser()
    import_cmd.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_falls_back_to_self_calibration_when_the_calibration_is_unusable(tmp_path, capsys):
    write_frames(tmp_path / "a", "BODY_25", labelled())
    write_frames(tmp_path / "b", "BODY_25", labelled())
    bad = tmp_path / "calib.toml"
    bad.write_text("[cam_01]\nmatrix = 3")
    out = tmp_path / "s.jsonl"
    argv = [
        "import",
        "openpose",
        str(tmp_path / "a"),
        str(tmp_path / "b"),
        "-o",
        str(out),
        "--fps",
        "30",
        "--layout",
        "BODY_25",
    ]
    assert run_cli([*argv, "--calibration", str(bad), "--size", "1280x720"]) == 0
    assert "calibration_unusable" in capsys.readouterr().err
    stream = read_stream(out)
    assert len(stream.frames) == 6 and all(c.intrinsics is None for c in stream.header.cameras)
    assert run_cli([*argv, "--calibration", str(bad)]) == 2  # and then no size is known
    assert "image size" in capsys.readouterr().err


def test_imported_pose2sim_views_triangulate_to_the_true_arms(tmp_path):
    """Project moving arms into the two calibrated cameras (with their lens distortion), write
    OpenPose files, import with the calibration and estimate: the 3D comes back in metres."""
    cams = parse_calibration(CALIB)
    (tmp_path / "calib.toml").write_text(CALIB)
    rng = np.random.default_rng(0)
    frames = 60
    body = np.zeros((frames, 17, 3))
    body[:] = np.array([0.0, 0.0, 1.2]) + rng.uniform(-0.25, 0.25, (17, 3))
    phase = np.linspace(0, 2 * np.pi, frames)[:, None]
    for side, sign in ((0, 1.0), (1, -1.0)):
        s, e, w = ARM_JOINTS[side]
        body[:, s] = [0.0, sign * 0.19, 1.4]
        body[:, e] = body[:, s] + np.hstack([0.3 * np.sin(phase), sign * 0.05 + 0 * phase, -0.3 * np.cos(phase)])
        body[:, w] = body[:, e] + np.hstack([0.25 * np.cos(phase), sign * 0.1 + 0 * phase, 0.25 * np.sin(phase)])
    for cam, folder in zip(cams, ("c1", "c2"), strict=True):
        rvec = cv2.Rodrigues(cam.camera.R)[0]
        px = cv2.projectPoints(body.reshape(-1, 3), rvec, cam.camera.t, cam.camera.K, cam.distortions)[0]
        kp = np.concatenate([px.reshape(frames, 17, 2), np.full((frames, 17, 1), 0.9)], -1)
        write_frames(tmp_path / folder, "BODY_25", [[k] for k in kp])
    out = tmp_path / "s.jsonl"
    assert (
        run_cli(
            [
                "import",
                "openpose",
                str(tmp_path / "c1"),
                str(tmp_path / "c2"),
                "-o",
                str(out),
                "--calibration",
                str(tmp_path / "calib.toml"),
                "--fps",
                "30",
                "--layout",
                "BODY_25",
            ]
        )
        == 0
    )
    stream = read_stream(out)
    assert stream.header.cameras[0].intrinsics.fx == pytest.approx(1681.24, abs=0.01)
    calib = cameras_by_id([c.id for c in stream.header.cameras], cams)
    records = [
        r
        for r in estimate_multiview(stream, MultiviewConfig(ssga=None, offset=0.0), calib)
        if isinstance(r, MultiviewRecord)
    ]
    first = cams[0].camera
    truth = body @ first.R.T + first.t  # camera 1's frame
    est = np.array([r.points3d for r in records])
    assert len(records) == frames
    assert np.nanmedian(np.linalg.norm(est - truth, axis=-1)) < 0.005  # 5 mm


# The shared recordings, ../shared/data next to the repository (TAISO_SHARED_DATA elsewhere, e.g. a worktree).
SHARED = Path(os.environ.get("TAISO_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared/data"))
SHARED_CALIB = SHARED / "pose2sim_multiperson/calibration/Calib.toml"


def tiny_video(path, fps, size):
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    for _ in range(3):
        writer.write(np.zeros((size[1], size[0], 3), np.uint8))
    writer.release()


def test_two_of_four_calibrated_cameras_match_by_name_and_fps_comes_from_the_videos(tmp_path, capsys):
    """The failures a user met: the four-camera calibration was refused for two folders, then
    `--size` was demanded, and 30 fps was assumed for a 60 fps recording."""
    if not SHARED_CALIB.is_file():
        pytest.fail(f"{SHARED_CALIB} is missing (../shared/data)")
    for cam in ("cam01", "cam03"):  # Pose2Sim's project layout: videos/camNN.mp4, pose/camNN_json/
        tiny_video(tmp_path / "videos" / f"{cam}.mp4", 60, (1088, 1920) if cam == "cam01" else (544, 960))
        write_frames(tmp_path / "pose" / f"{cam}_json", "COCO_18", labelled())
    out = tmp_path / "s.jsonl"
    argv = [
        "import",
        "openpose",
        str(tmp_path / "pose" / "cam03_json"),
        str(tmp_path / "pose" / "cam01_json"),
        "-o",
        str(out),
        "--calibration",
        str(SHARED_CALIB),
    ]
    assert run_cli(argv) == 0
    captured = capsys.readouterr()
    assert "size_mismatch: cam03.mp4 is 544x960 but the calibration's cam_03 is 1088x1920" in captured.err
    assert "with calibration" in captured.out and "60 fps" in captured.out
    stream = read_stream(out)
    assert stream.header.fps == 60
    assert [c.id for c in stream.header.cameras] == ["cam03", "cam01"]
    assert stream.header.cameras[0].intrinsics.fx == pytest.approx(1681.598, abs=0.001)  # cam_03's K
    assert stream.header.cameras[1].intrinsics.fx == pytest.approx(1681.245, abs=0.001)  # cam_01's K
    assert stream.header.meta["calibration"]["cam03"]["name"] == "cam_03"
    assert [f.t for f in stream.frames if f.camera == "cam01"] == pytest.approx([0, 1 / 60, 2 / 60])


def test_without_calibration_the_size_comes_from_the_video_and_a_missing_video_needs_fps(tmp_path, capsys):
    tiny_video(tmp_path / "front.mp4", 25, (320, 240))
    write_frames(tmp_path / "front", "COCO_18", labelled())
    write_frames(tmp_path / "side", "COCO_18", labelled())
    out = tmp_path / "s.jsonl"
    assert run_cli(["import", "openpose", str(tmp_path / "front"), "-o", str(out)]) == 0
    stream = read_stream(out)
    assert stream.header.fps == 25 and (stream.header.cameras[0].width, stream.header.cameras[0].height) == (320, 240)
    capsys.readouterr()
    assert run_cli(["import", "openpose", str(tmp_path / "front"), str(tmp_path / "side"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no video next to" in err and "give --fps" in err
    assert run_cli(["import", "openpose", str(tmp_path / "side"), "-o", str(out), "--fps", "50"]) == 2
    assert "give --size WxH" in capsys.readouterr().err


def test_unmatched_calibration_names_fall_back_without_it(tmp_path, capsys):
    write_frames(tmp_path / "left", "COCO_18", labelled())
    out = tmp_path / "s.jsonl"
    argv = [
        "import",
        "openpose",
        str(tmp_path / "left"),
        "-o",
        str(out),
        "--calibration",
        str(SHARED_CALIB),
        "--fps",
        "30",
        "--size",
        "1088x1920",
    ]
    assert run_cli(argv) == 0
    assert "calibration_mismatch: the folders (left) do not match" in capsys.readouterr().err
    assert read_stream(out).header.cameras[0].intrinsics is None
