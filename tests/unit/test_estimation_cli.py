"""`taiso estimate`, `taiso score` and `taiso synth` as a user runs them."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

STREAMS = Path(__file__).parents[1] / "data" / "streams"
FAST = ["--agents", "80", "--iterations", "200"]


def taiso(*args, check=True):
    proc = subprocess.run([sys.executable, "-m", "server.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_estimate_writes_one_line_per_frame_and_person(tmp_path):
    out = tmp_path / "angles.jsonl"
    taiso("estimate", STREAMS / "arms_up_two_people.jsonl", "-o", out, *FAST)
    records = [json.loads(line) for line in out.read_text().splitlines()]
    frames = len(STREAMS.joinpath("arms_up_two_people.jsonl").read_text().splitlines()) - 1
    assert len(records) == 2 * frames
    assert {r["person"] for r in records} == {0, 1}
    tracked = [r for r in records if r["status"] == "tracking"]
    assert len(tracked) > 0.6 * len(records)
    r = tracked[-1]
    assert len(r["angles"]["left"]) == 4 and len(r["angles"]["right"]) == 4
    assert set(r["joints3d"]) == {f"{s}_{j}" for s in ("left", "right") for j in ("shoulder", "elbow", "wrist")}
    assert r["joints3d"]["left_shoulder"][0] > 0 > r["joints3d"]["right_shoulder"][0]  # about the midpoint
    assert {r["pose"] for r in tracked} >= {"arms_up"}


def test_estimate_is_deterministic_for_a_seed(tmp_path):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    for out in (a, b):
        taiso("estimate", STREAMS / "pose2_forward.jsonl", "-o", out, "--seed", "4", *FAST)
    assert a.read_text() == b.read_text()


def test_score_names_the_best_matching_template():
    proc = taiso("score", STREAMS / "pose2_forward.jsonl", "--template", "pose2", *FAST)
    assert "DTW against pose2" in proc.stdout and "best match: pose2" in proc.stdout


def test_synth_then_estimate_round_trip(tmp_path):
    stream = tmp_path / "wave.jsonl"
    taiso("synth", "pose3", "-o", stream, "--noise", "2", "--drop", "0.1", "--cameras", "2", "--seed", "1")
    header = json.loads(stream.read_text().splitlines()[0])
    assert [c["id"] for c in header["cameras"]] == ["cam0", "cam1"]
    proc = taiso("score", stream, "--template", "pose3", *FAST)
    assert proc.stdout.count("best match: pose3") == 1  # both cameras estimate one person


def test_estimate_uses_both_cameras_of_a_two_camera_stream(tmp_path):
    stream, out = tmp_path / "two.jsonl", tmp_path / "out.jsonl"
    taiso("synth", "pose2", "-o", stream, "--cameras", "2", "--noise", "1", "--seed", "3", "--repeat", "2")
    proc = taiso("estimate", stream, "-o", out, *FAST)
    assert "self_calibrated" in proc.stderr
    records = [json.loads(line) for line in out.read_text().splitlines()]
    two_view = [r for r in records if r.get("views") == ["cam0", "cam1"]]
    assert len(two_view) > 0.8 * len(records) and two_view[-1]["units"] == "m"
    single = tmp_path / "single.jsonl"
    taiso("estimate", stream, "-o", single, "--single-view", *FAST)
    assert {json.loads(line)["camera"] for line in single.read_text().splitlines()} == {"cam0", "cam1"}


def test_unreadable_calibration_file_falls_back_to_self_calibration(tmp_path):
    bad = tmp_path / "calib.toml"
    bad.write_text("[cam_1\nname = ")
    proc = taiso("estimate", STREAMS / "pose3_wave_two_cameras.jsonl", "-o", tmp_path / "o.jsonl",
                 "--calibration", bad, *FAST)  # fmt: skip
    assert "falling back to self-calibration" in proc.stderr


def test_malformed_stream_is_rejected_with_line_and_reason(tmp_path):
    bad = tmp_path / "bad.jsonl"
    lines = STREAMS.joinpath("pose2_forward.jsonl").read_text().splitlines()[:5]
    bad.write_text("\n".join(lines[:3] + ["{broken"] + lines[3:]) + "\n")
    proc = taiso("estimate", bad, check=False)
    assert proc.returncode == 2 and "line 4" in proc.stderr and "not valid JSON" in proc.stderr


def test_bad_lines_are_skipped_with_a_warning_and_the_rest_estimated(tmp_path):
    src = STREAMS.joinpath("pose2_forward.jsonl").read_text().splitlines()
    frame = json.loads(src[1])
    short = dict(frame, frame=1000, t=1000.0, people=[{"id": 0, "keypoints": frame["people"][0]["keypoints"][:12]}])
    empty = dict(frame, frame=1001, t=1001.0, people=[])
    stream = tmp_path / "mixed.jsonl"
    stream.write_text("\n".join(src[:80] + ['{"camera": "nope", "t": 1, "frame": 1}', json.dumps(short),
                                            json.dumps(empty)] + src[80:]) + "\n")  # fmt: skip
    out = tmp_path / "o.jsonl"
    proc = taiso("estimate", stream, "-o", out, *FAST)
    assert "line 81: skipped: unknown camera" in proc.stderr
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert any(r.get("problem") == "wrong_keypoint_count" for r in records)
    assert records[-1]["status"] in ("tracking", "bad_input")  # out-of-order frames after the jump
    assert sum(r["status"] == "tracking" for r in records) > 40


@pytest.mark.parametrize("args", [["estimate", "/nonexistent.jsonl"], ["score", "x.jsonl"]])
def test_missing_inputs_give_an_error_not_a_traceback(args):
    proc = taiso(*args, *(["--template", "pose1"] if args[0] == "score" else []), check=False)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_smooth_averages_each_frame_with_its_neighbours_and_0_turns_it_off(tmp_path):
    out = {}
    for smooth in ("0", "0.1"):
        out[smooth] = tmp_path / f"{smooth}.jsonl"
        taiso("estimate", STREAMS / "pose2_forward.jsonl", "-o", out[smooth], "--smooth", smooth, *FAST)
    raw, smooth = ([json.loads(line) for line in out[k].read_text().splitlines()] for k in ("0", "0.1"))
    assert [(r["frame"], r["status"]) for r in raw] == [(r["frame"], r["status"]) for r in smooth]
    i = next(i for i in range(3, len(raw) - 3) if all(r["status"] == "tracking" for r in raw[i - 3 : i + 4]))
    near = [r for r in raw if r["status"] == "tracking" and abs(r["t"] - raw[i]["t"]) <= 0.1 + 1e-9]
    expected = [sum(r["angles"]["left"][k] for r in near) / len(near) for k in range(4)]
    assert smooth[i]["angles"]["left"] == pytest.approx(expected, abs=1e-4)
    proc = taiso("estimate", STREAMS / "pose2_forward.jsonl", "--smooth", "-1", check=False)
    assert proc.returncode != 0 and "--smooth" in proc.stderr and "Traceback" not in proc.stderr


def test_every_command_has_help():
    for cmd in ("estimate", "score", "synth"):
        assert "usage: taiso " + cmd in taiso(cmd, "--help").stdout


def test_a_recording_of_peoples_backs_says_so_on_stderr(tmp_path):
    # issue 15: one camera is least sure from behind; a researcher's recording filmed that way
    # is told, and still estimated (exit 0)
    from server.estimation.keypoints import MIRROR

    lines = STREAMS.joinpath("pose2_forward.jsonl").read_text().splitlines()
    back = [lines[0]]
    for line in lines[1:]:
        frame = json.loads(line)
        for person in frame["people"]:  # the labels of a back view: the left shoulder on the image's left
            person["keypoints"] = [person["keypoints"][i] for i in MIRROR]
            person.pop("world", None)
        back.append(json.dumps(frame))
    stream = tmp_path / "back.jsonl"
    stream.write_text("\n".join(back) + "\n")
    proc = taiso("estimate", stream, "-o", tmp_path / "back_out.jsonl", *FAST)
    records = [json.loads(line) for line in (tmp_path / "back_out.jsonl").read_text().splitlines()]
    assert any(r.get("problem") == "facing_away" for r in records)
    assert "back to the camera" in proc.stderr
    front = taiso("estimate", STREAMS / "pose2_forward.jsonl", "-o", tmp_path / "front_out.jsonl", *FAST)
    assert "back to the camera" not in front.stderr
