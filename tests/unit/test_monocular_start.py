"""One camera without a T-pose (issue 15, point 1): tracking from the first second, the source of
the limb lengths in the output, and a stream that yields no angles says why."""

import json
import subprocess
import sys

import numpy as np

from server.estimation.body_measures import BodyMeasures
from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PersonPipeline, PipelineConfig
from server.estimation.synthetic import Body, Camera, render, to_stream, tpose_lead_in
from server.estimation.templates import load_template
from server.protocol.stream import write_stream

FAST = SSGAConfig(agents=100, iterations=300)
CAM = Camera()
K = (CAM.fx, CAM.fy, CAM.cx, CAM.cy)


def feed(pipe, kps, fps=30.0):
    return [pipe.push(k, i / fps) for i, k in enumerate(kps)]


def taiso(*args):
    return subprocess.run([sys.executable, "-m", "server.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def test_tracking_starts_on_the_first_frame_without_a_tpose():
    truth = load_template("arms_up").angles  # from rest, both arms raised high: never a T-pose
    r = render(truth, [CAM], noise_px=2.0, seed=1)
    events = feed(PersonPipeline(PipelineConfig(ssga=FAST, intrinsics=K), seed=0), r.keypoints[0])
    assert all(e.status == "tracking" for e in events[:30])
    assert {e.body_source for e in events} == {"stream"}
    px = CAM.fx / 2.0  # pixels per metre at the person's 2 m
    est = np.array([e.joints3d for e in events]) / px
    wrist = np.linalg.norm((est[:, :, 2] - est[:, :, 0]) - (r.arms_world[:, :, 2] - r.arms_world[:, :, 0]), axis=-1)
    assert np.median(wrist) < 0.10 * Body().arm_length


def test_stream_lengths_approach_the_true_lengths_as_the_arms_move():
    truth = load_template("pose2").angles
    kps = render(truth, [CAM], noise_px=2.0, seed=2).keypoints[0]
    pipe = PersonPipeline(PipelineConfig(ssga=FAST, intrinsics=K), seed=0)
    feed(pipe, kps)
    body = Body()
    px = CAM.fx / 2.0  # pixels per metre at the person's 2 m
    assert abs(pipe.lengths.upper_arm[0] / (body.upper_arm * px) - 1) < 0.1
    assert abs(pipe.lengths.forearm[0] / (body.forearm * px) - 1) < 0.1


def test_a_held_tpose_replaces_the_stream_estimate():
    truth = load_template("arms_side").angles
    kps = render(np.concatenate([tpose_lead_in(truth[0]), truth]), [CAM], noise_px=1.0).keypoints[0]
    events = feed(PersonPipeline(PipelineConfig(ssga=FAST, intrinsics=K), seed=0), kps)
    assert events[0].status == "tracking" and events[0].body_source == "stream"
    assert events[-1].body_source == "tpose"


def test_stored_measures_are_named_as_the_source():
    kps = render(load_template("arms_side").angles[:20], [CAM]).keypoints[0]
    pipe = PersonPipeline(PipelineConfig(ssga=FAST), seed=0, body=BodyMeasures.from_height(1.7))
    assert feed(pipe, kps)[-1].body_source == "height"
    pipe.use_measures(BodyMeasures(0.3, 0.25, 0.38, "measured"))
    assert feed(pipe, kps[:1] * 0 + kps[:1])[0].status == "bad_input"  # t went back: skipped, kept
    assert pipe.push(kps[0], 5.0).body_source == "measured"


def test_estimate_without_a_tpose_gives_angles_and_their_source(tmp_path):
    truth = load_template("arms_up").angles
    header, frames = to_stream([render(truth, [CAM], noise_px=2.0, seed=3)], [CAM])
    stream, out = tmp_path / "no_tpose.jsonl", tmp_path / "out.jsonl"
    write_stream(stream, header, frames)
    proc = taiso("estimate", stream, "-o", out, "--agents", "80", "--iterations", "200")
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert all(r["status"] == "tracking" for r in records[:30])
    assert {r["body_source"] for r in records} == {"stream"}


def test_estimate_of_a_stream_without_any_angles_says_why_and_fails(tmp_path):
    kps = render(load_template("arms_up").angles[:30], [CAM]).keypoints
    kps[..., [5, 6], 2] = 0.0  # the detector never found the shoulders
    rendered = render(load_template("arms_up").angles[:30], [CAM])
    rendered.keypoints[...] = kps
    header, frames = to_stream([rendered], [CAM])
    stream = tmp_path / "no_shoulders.jsonl"
    write_stream(stream, header, frames)
    proc = taiso("estimate", stream, "-o", tmp_path / "out.jsonl", "--agents", "20", "--iterations", "20")
    assert proc.returncode == 1
    assert "no angles" in proc.stderr and "no_shoulders" in proc.stderr
