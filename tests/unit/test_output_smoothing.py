"""The centred average of a recording's one-camera output (server/estimation/output_smoothing.py)."""

import numpy as np
import pytest

from server.estimation.optimisers import SSGAConfig
from server.estimation.output_smoothing import smooth_records
from server.estimation.stream_estimation import EstimationOptions, estimate_lines
from server.estimation.synthetic import Camera, render, to_stream
from server.estimation.templates import load_template
from server.protocol.stream import LineIssue

HALF = 1 / 15 + 1e-9  # two frames either side at 30 frames/s


def rec(t, value, person=0, camera="cam0", status="tracking"):
    r = {"camera": camera, "frame": round(30 * t), "t": t, "person": person, "status": status}
    if status == "tracking":
        r["angles"] = {"left": [value, 0.0, 0.5, 0.5], "right": [0.0, 0.0, -0.5, 0.5]}
        r["joints3d"] = {"left_wrist": [value, 2 * value, 0.0]}
    return r


def left(records):
    return [r["angles"]["left"][0] if "angles" in r else None for r in records if isinstance(r, dict)]


def test_each_frame_is_the_mean_of_its_person_two_frames_either_side_in_the_same_order():
    items = [rec(i / 30, float(i)) for i in range(6)]
    out = list(smooth_records(items, HALF))
    assert [r["frame"] for r in out] == list(range(6))
    assert left(out) == pytest.approx([1.0, 1.5, 2.0, 3.0, 3.5, 4.0])
    assert out[2]["joints3d"]["left_wrist"] == pytest.approx([2.0, 4.0, 0.0])
    assert "pose" in out[2] and "pose_confidence" in out[2]


def test_the_window_stops_where_the_person_was_not_tracked_and_other_people_are_apart():
    items = [rec(0.0, 0.0), rec(0.0, 100.0, person=1), rec(1 / 30, 3.0), rec(1 / 30, 100.0, person=1),
             rec(2 / 30, 0.0, status="no_person"), rec(3 / 30, 9.0), rec(4 / 30, 12.0)]  # fmt: skip
    out = list(smooth_records(items, HALF))
    assert left(out) == pytest.approx([1.5, 100.0, 1.5, 100.0, None, 10.5, 10.5])


def test_other_items_pass_through_in_place_and_zero_turns_it_off():
    issue = LineIssue(line=3, reason="not JSON")
    items = [rec(0.0, 0.0), issue, rec(1 / 30, 3.0)]
    out = list(smooth_records(items, HALF))
    assert out[1] is issue and left(out) == pytest.approx([1.5, 1.5])
    assert list(smooth_records(items, 0.0)) == items


def test_a_record_waits_only_for_its_window_and_a_quiet_camera_is_not_waited_for():
    stream = iter([rec(0.0, 0.0, camera="b")] + [rec(i / 30, 0.0, camera="a") for i in range(60)])
    out = smooth_records(stream, HALF)
    assert next(out)["camera"] == "b"  # camera a's stream passed b's window by more than a second
    first_a = next(out)
    assert first_a["camera"] == "a" and first_a["frame"] == 0


def test_on_a_noisy_recording_the_average_is_nearer_the_truth_than_each_frame():
    motion = load_template("arms_side").angles
    cam = Camera()
    r = render(motion, [cam], noise_px=6.0, seed=4)
    header, lines = to_stream([r], [cam], fps=30.0)
    fast = SSGAConfig(agents=60, iterations=150)

    def errors(smooth):
        out = [x for x in estimate_lines(header, lines, EstimationOptions(ssga=fast, smooth=smooth))
               if isinstance(x, dict) and "angles" in x]  # fmt: skip
        est = np.array([[x["angles"][side] for side in ("left", "right")] for x in out])
        return np.degrees(np.abs(est[:, :, 2:] - motion[[x["frame"] for x in out]][:, :, 2:])).mean()

    raw, smoothed = errors(0.0), errors(1 / 15)
    assert smoothed < 0.9 * raw, (raw, smoothed)


def test_a_joint_that_could_not_be_placed_stays_null():
    a, b = rec(0.0, 1.0), rec(1 / 30, 3.0)
    a["joints3d"]["left_elbow"] = [None, None, None]
    b["joints3d"]["left_elbow"] = [1.0, 1.0, 1.0]
    out = list(smooth_records([a, b], HALF))
    assert out[0]["joints3d"]["left_elbow"] == [None, None, None]
    assert out[1]["joints3d"]["left_elbow"] == [1.0, 1.0, 1.0]
    assert out[0]["joints3d"]["left_wrist"] == pytest.approx([2.0, 4.0, 0.0])
