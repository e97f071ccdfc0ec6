"""Every `taiso` command that writes JSON writes strict JSON (RFC 8259): what is unknown is null,
never a bare NaN or Infinity token, which strict parsers (JavaScript's JSON.parse, jq, Go, Rust)
reject. Each output is parsed with a parser that refuses those tokens."""

from __future__ import annotations

import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from server.cli import main
from server.commands.strict_json import dumps
from server.estimation.importers.calibration_toml import read_calibration
from server.estimation.keypoints import ARM_JOINTS, JOINT
from server.protocol.stream import (
    FORMAT_NAME,
    FORMAT_VERSION,
    CameraInfo,
    FrameLine,
    Intrinsics,
    PersonKeypoints,
    StreamHeader,
    write_stream,
)

SHARED = Path(os.environ.get("TAISO_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared/data"))
CALIB = SHARED / "pose2sim_multiperson/calibration/Calib.toml"
FAST = ["--agents", "20", "--iterations", "20"]


def refuse(token: str):
    raise ValueError(f"not strict JSON: bare {token}")


def strict_lines(path: Path) -> list:
    text = path.read_text(encoding="utf-8")
    assert text.endswith("\n")
    return [json.loads(line, parse_constant=refuse) for line in text.splitlines()]


def two_calibrated_views(tmp_path: Path) -> Path:
    """Arms moving in front of two of the Pose2Sim cameras, projected with their calibration;
    the right elbow and wrist are not seen by either camera in frames 20-39, so nothing can be
    triangulated there: their 3D is unknown."""
    if not CALIB.is_file():
        pytest.fail(f"{CALIB} is missing (../shared/data)")
    cams = read_calibration(CALIB)[:2]
    frames = 60
    rng = np.random.default_rng(0)
    body = np.zeros((frames, 17, 3))
    body[:] = np.array([0.0, 0.0, 1.2]) + rng.uniform(-0.25, 0.25, (17, 3))
    phase = np.linspace(0, 2 * np.pi, frames)[:, None]
    for side, sign in ((0, 1.0), (1, -1.0)):
        s, e, w = ARM_JOINTS[side]
        body[:, s] = [0.0, sign * 0.19, 1.4]
        body[:, e] = body[:, s] + np.hstack([0.3 * np.sin(phase), sign * 0.05 + 0 * phase, -0.3 * np.cos(phase)])
        body[:, w] = body[:, e] + np.hstack([0.25 * np.cos(phase), sign * 0.1 + 0 * phase, 0.25 * np.sin(phase)])
    headers, lines = [], []
    for cal in cams:
        cam = cal.camera
        K = cam.K
        headers.append(
            CameraInfo(
                id=cal.name,
                width=cam.width,
                height=cam.height,
                intrinsics=Intrinsics(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2]),
            )
        )
        px = cv2.projectPoints(body.reshape(-1, 3), cv2.Rodrigues(cam.R)[0], cam.t, K, None)[0].reshape(frames, 17, 2)
        for k in range(frames):
            kp = [[float(x), float(y), 0.9] for x, y in px[k]]
            if 20 <= k < 40:
                for j in ("right_elbow", "right_wrist"):
                    kp[JOINT[j]] = [None, None, 0.0]
            lines.append(FrameLine(camera=cal.name, t=k / 30, frame=k, people=[PersonKeypoints(id=0, keypoints=kp)]))
    lines.sort(key=lambda f: (f.t, f.camera))
    path = tmp_path / "two.jsonl"
    header = StreamHeader(format=FORMAT_NAME, version=FORMAT_VERSION, fps=30, cameras=headers)
    write_stream(path, header, lines)
    return path


def test_estimate_with_two_calibrated_cameras_writes_null_for_unknown_3d(tmp_path):
    """The failure a user met: `tracking` lines carried bare NaN tokens in `joints3d`."""
    stream = two_calibrated_views(tmp_path)
    out = tmp_path / "angles.jsonl"
    assert main(["estimate", str(stream), "--calibration", str(CALIB), "-o", str(out), *FAST]) == 0
    records = strict_lines(out)
    assert len(records) == 60
    unknown = [r for r in records if r.get("joints3d", {}).get("right_wrist") == [None, None, None]]
    assert unknown, "the frames where no camera saw the right wrist should say so with null"


def test_every_json_writing_command_writes_strict_json(tmp_path):
    one, two = tmp_path / "one.jsonl", tmp_path / "two.jsonl"
    assert main(["synth", "pose1", "-o", str(one), "--noise", "2", "--drop", "0.2", "--outliers", "0.05"]) == 0
    assert main(["synth", "pose2", "-o", str(two), "--cameras", "2", "--drop", "0.3"]) == 0
    throws = tmp_path / "throws.jsonl"
    assert main(["boccia", "--synth-stream", str(throws), "--throws", "1"]) == 0
    for source in (one, two):
        out = tmp_path / f"angles-{source.name}"
        assert main(["estimate", str(source), "-o", str(out), *FAST]) == 0
        assert strict_lines(out)
    folder = tmp_path / "op"
    folder.mkdir()
    flat = np.zeros((18, 3))
    flat[[0, 2, 5]] = [[500, 300, 0.9], [450, 400, 0.8], [550, 400, 0.8]]  # COCO-18: nose and shoulders only
    people = [{"pose_keypoints_2d": flat.ravel().tolist()}]
    (folder / "op_000000000000_keypoints.json").write_text(json.dumps({"people": people}))
    imported = tmp_path / "imported.jsonl"
    assert main(["import", "openpose", str(folder), "-o", str(imported), "--fps", "30", "--size", "1000x800"]) == 0
    images = tmp_path / "images"
    images.mkdir()
    cv2.imwrite(str(images / "0.jpg"), np.full((240, 320, 3), 128, np.uint8))
    detected = tmp_path / "detected.jsonl"
    assert main(["detect", str(images), "-o", str(detected), "--model", "lite"]) == 0
    for path in (one, two, throws, imported, detected):
        lines = strict_lines(path)
        assert lines[0]["format"] == "taiso-keypoints" and len(lines) > 1


def test_the_writer_turns_every_non_finite_number_into_null_and_refuses_what_is_not_json():
    assert dumps({"a": [1.5, float("nan"), (float("inf"), -float("inf"))], "b": {"c": float("nan")}}) == (
        '{"a":[1.5,null,[null,null]],"b":{"c":null}}'
    )
    with pytest.raises(TypeError):
        dumps({"a": object()})
