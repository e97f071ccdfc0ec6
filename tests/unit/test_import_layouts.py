"""OpenPose-format JSON in every keypoint layout Taiso imports, built from the layouts' published
keypoint orders (OpenPose's output docs and experimental models README; Pose2Sim's skeletons for
HALPE_26 and COCO_133, the layouts its RTMPose path writes), independent of the importer's tables.

The layout is recognised from the data where that is unambiguous: by the number of keypoints,
and for the two 25-point layouts (BODY_25 and BODY_25B) by the anatomy (BODY_25's neck lies
between its shoulders; BODY_25B's eyes lie next to its nose).
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from server.commands import import_cmd
from server.estimation.importers.openpose import OpenPoseError, import_openpose
from server.protocol.stream import read_stream


def names(text: str) -> list[str]:
    return text.split()


COCO17 = names(
    "Nose LEye REye LEar REar LShoulder RShoulder LElbow RElbow LWrist RWrist LHip RHip LKnee RKnee LAnkle RAnkle"
)
PUBLISHED = {
    "BODY_25": names("Nose Neck RShoulder RElbow RWrist LShoulder LElbow LWrist MidHip RHip RKnee RAnkle LHip LKnee "
                     "LAnkle REye LEye REar LEar LBigToe LSmallToe LHeel RBigToe RSmallToe RHeel"),
    "BODY_25B": COCO17 + names("UpperNeck HeadTop LBigToe LSmallToe LHeel RBigToe RSmallToe RHeel"),
    "COCO_18": names("Nose Neck RShoulder RElbow RWrist LShoulder LElbow LWrist RHip RKnee RAnkle LHip LKnee LAnkle "
                     "REye LEye REar LEar"),
    "HALPE_26": COCO17 + names("Head Neck Hip LBigToe RBigToe LSmallToe RSmallToe LHeel RHeel"),
    "COCO_133": COCO17 + names("LBigToe LSmallToe LHeel RBigToe RSmallToe RHeel")
    + [f"face{i}" for i in range(68)] + [f"lhand{i}" for i in range(21)] + [f"rhand{i}" for i in range(21)],
}  # fmt: skip


def body(frame: int, shift: float = 0.0, scale: float = 1.0) -> dict[str, tuple[float, float]]:
    """A person facing the camera (their left on the image's right), arms moving with `frame`."""
    a = 0.3 * np.sin(frame / 3)
    p = {
        "Nose": (540, 400), "LEye": (555, 385), "REye": (525, 385), "LEar": (575, 395), "REar": (505, 395),
        "LShoulder": (630, 520), "RShoulder": (450, 520), "LHip": (600, 900), "RHip": (480, 900),
        "LKnee": (605, 1150), "RKnee": (475, 1150), "LAnkle": (610, 1400), "RAnkle": (470, 1400),
        "LBigToe": (630, 1440), "RBigToe": (450, 1440), "LSmallToe": (650, 1430), "RSmallToe": (430, 1430),
        "LHeel": (605, 1415), "RHeel": (475, 1415), "HeadTop": (540, 320), "Head": (540, 340),
        "UpperNeck": (540, 470),
    }  # fmt: skip
    p["LElbow"] = (630 + 180 * np.cos(1.2 - a), 520 + 180 * np.sin(1.2 - a))
    p["RElbow"] = (450 - 180 * np.cos(1.2 + a), 520 + 180 * np.sin(1.2 + a))
    p["LWrist"] = (p["LElbow"][0] + 30, p["LElbow"][1] + 150)
    p["RWrist"] = (p["RElbow"][0] - 30, p["RElbow"][1] + 150)
    p["Neck"] = (540, 522)
    p["MidHip"] = p["Hip"] = (540, 902)
    for i in range(68):
        p[f"face{i}"] = (540 + 25 * np.cos(i / 10), 400 + 30 * np.sin(i / 10))
    for side in "lr":
        wx, wy = p[f"{side.upper()}Wrist"]
        for i in range(21):
            p[f"{side}hand{i}"] = (wx + i, wy + 20 + i)
    return {k: (float(x * scale + shift), float(y * scale)) for k, (x, y) in p.items()}


def write_layout(folder, layout: str, frames: int = 4, people=((0.0, 1.0), (600.0, 0.6))) -> list:
    """One OpenPose JSON file per frame; returns the true COCO-17 points per frame and person."""
    folder.mkdir(parents=True)
    names = PUBLISHED[layout]
    truth = []
    for k in range(frames):
        out, seen = [], []
        for shift, scale in people:
            pts = body(k, shift, scale)
            flat = [v for name in names for v in (*pts[name], 0.8)]
            out.append({"person_id": [-1], "pose_keypoints_2d": flat})
            seen.append([pts[n] for n in COCO17])
        (folder / f"{folder.name}_{k:012d}_keypoints.json").write_text(json.dumps({"version": 1.3, "people": out}))
        truth.append(seen)
    return truth


def coco17_of(frames, camera: str) -> list:
    return [[[tuple(kp[:2]) for kp in p.keypoints] for p in f.people] for f in frames if f.camera == camera]


@pytest.mark.parametrize("layout", list(PUBLISHED))
def test_every_layout_is_recognised_from_the_data_and_mapped_by_joint_name(tmp_path, layout):
    truth = write_layout(tmp_path / "cam01", layout)
    header, frames, skipped, _ = import_openpose([tmp_path / "cam01"], fps=60.0, size=(1088, 1920))
    assert not skipped
    assert header.meta["layouts"] == {"cam01": layout}
    got = coco17_of(frames, "cam01")
    assert np.allclose(np.array(got), np.array(truth))


def test_body25b_is_not_read_as_body25(tmp_path):
    """The failure a user met: BODY_25B output (Pose2Sim supports it) was read as BODY_25 without
    a word, giving elbows and wrists from the wrong joints."""
    truth = write_layout(tmp_path / "cam", "BODY_25B")
    _, frames, _, _ = import_openpose([tmp_path / "cam"], fps=30.0, size=(1088, 1920))
    got = np.array(coco17_of(frames, "cam"))
    assert np.allclose(got, np.array(truth)), "BODY_25B keypoints were mapped as another layout"


def test_an_explicit_layout_wins_and_a_wrong_count_for_it_is_an_error(tmp_path):
    truth = write_layout(tmp_path / "cam", "BODY_25B")
    _, frames, _, _ = import_openpose([tmp_path / "cam"], fps=30.0, size=(1088, 1920), layout="body-25b")
    assert np.allclose(np.array(coco17_of(frames, "cam")), np.array(truth))
    with pytest.raises(OpenPoseError, match="HALPE_26 has 26 keypoints"):
        import_openpose([tmp_path / "cam"], fps=30.0, size=(1088, 1920), layout="HALPE_26")
    with pytest.raises(OpenPoseError, match="unknown layout 'BODY_99'"):
        import_openpose([tmp_path / "cam"], fps=30.0, size=(1088, 1920), layout="BODY_99")


def test_a_25_point_layout_the_data_cannot_tell_asks_for_layout(tmp_path):
    folder = tmp_path / "cam"
    folder.mkdir()
    flat = np.zeros((25, 3))
    flat[0] = (540, 400, 0.9)  # a nose alone: no neck, shoulders or eyes to tell BODY_25 from BODY_25B
    (folder / "cam_000000000000_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": flat.ravel().tolist()}]})
    )
    with pytest.raises(OpenPoseError, match="BODY_25 or BODY_25B.*--layout"):
        import_openpose([folder], fps=30.0, size=(1088, 1920))


def test_an_unknown_keypoint_count_is_a_clear_error_not_an_empty_stream(tmp_path):
    folder = tmp_path / "cam"
    folder.mkdir()
    (folder / "cam_000000000000_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": [1.0] * 99}]})
    )  # 33 points: BlazePose, not OpenPose
    with pytest.raises(OpenPoseError, match="33 keypoints.*BODY_25.*COCO_133"):
        import_openpose([folder], fps=30.0, size=(1088, 1920))


def test_each_camera_has_its_own_layout_and_one_camera_must_not_mix_them(tmp_path):
    truth = write_layout(tmp_path / "a", "HALPE_26")
    write_layout(tmp_path / "b", "COCO_133")
    write_layout(tmp_path / "c", "BODY_25B")
    header, frames, _, _ = import_openpose([tmp_path / n for n in "abc"], fps=30.0, size=(1088, 1920))
    assert header.meta["layouts"] == {"a": "HALPE_26", "b": "COCO_133", "c": "BODY_25B"}
    for camera in "abc":
        assert np.allclose(np.array(coco17_of(frames, camera)), np.array(truth))
    write_layout(tmp_path / "d", "HALPE_26")
    (tmp_path / "d" / "d_000000000099_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": [500.0, 500.0, 0.9] * 133}]})
    )
    with pytest.raises(OpenPoseError, match="mix different layouts"):
        import_openpose([tmp_path / "d"], fps=30.0, size=(1088, 1920))


def run_cli(argv):
    parser = argparse.ArgumentParser()
    import_cmd.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_layout_option_and_its_error(tmp_path, capsys):
    write_layout(tmp_path / "cam", "BODY_25")
    out = tmp_path / "s.jsonl"
    base = ["import", "openpose", str(tmp_path / "cam"), "-o", str(out), "--fps", "60", "--size", "1088x1920"]
    assert run_cli([*base, "--layout", "COCO_18"]) == 1
    assert "COCO_18 has 18 keypoints" in capsys.readouterr().err
    assert run_cli(base) == 0
    assert "BODY_25" in capsys.readouterr().out
    assert read_stream(out).header.meta["layouts"] == {"cam": "BODY_25"}
