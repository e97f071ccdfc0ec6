"""The depth-camera path (issue 20): frames, recordings, sources, renderer, GNG-U, PSO skeleton."""

from __future__ import annotations

import json

import numpy as np
import pytest

from server.estimation.depth.body import ARM_JOINTS, JOINTS, BodyShape, joints
from server.estimation.depth.body_kernels import LENGTH_NAMES, TABLE, body_joints_kernel
from server.estimation.depth.frames import DepthFrame, DepthIntrinsics, frame_problem, point_cloud
from server.estimation.depth.gng import GNGU
from server.estimation.depth.pipeline import DepthPersonPipeline
from server.estimation.depth.recording import DepthRecorder, DepthRecordingError, read_frames, read_header
from server.estimation.depth.render import Room, SensorFaults, render_depth
from server.estimation.depth.skeleton import T_POSE
from server.estimation.depth.sources import DepthCameraError, RealSenseDepth, RecordedDepth, SimulatedDepth
from server.estimation.depth.synthetic import DepthScene

K = DepthIntrinsics.default()


def frame(depth: np.ndarray, intrinsics: DepthIntrinsics = K) -> DepthFrame:
    return DepthFrame(depth, intrinsics, 0.0)


def test_unusable_frames_have_a_status_and_change_nothing():
    pipe = DepthPersonPipeline()
    cases = {
        "no_depth": np.zeros((240, 320), np.uint16),
        "saturated": np.full((240, 320), 65535, np.uint16),
        "wrong_size": np.full((120, 160), 2000, np.uint16),
        "wrong_type": np.full((240, 320), 2000.0),
        "too_few_points": np.where(np.arange(320 * 240).reshape(240, 320) < 100, 2000, 0).astype(np.uint16),
    }
    for code, depth in cases.items():
        assert frame_problem(frame(depth)) == code
        assert pipe.push(frame(depth)).status == code
    assert not pipe.foreground.ready  # none of them was learnt as the background


def test_recording_round_trip_and_damage(tmp_path):
    depth = (np.arange(240 * 320).reshape(240, 320) % 4000).astype(np.uint16)
    with DepthRecorder(tmp_path / "rec", K, fps=30, meta={"who": "test"}) as rec:
        for i in range(3):
            rec.write(DepthFrame(depth + i, K, i / 30, i))
        with pytest.raises(ValueError, match="size"):
            rec.write(DepthFrame(depth[:10], K, 1.0, 3))
    intrinsics, fps, meta = read_header(tmp_path / "rec")
    assert (intrinsics, fps, meta) == (K, 30.0, {"who": "test"})
    frames = list(read_frames(tmp_path / "rec"))
    assert [f.index for f in frames] == [0, 1, 2]
    assert all(np.array_equal(f.depth_mm, depth + i) for i, f in enumerate(frames))
    # a lost image reads as an empty frame; a damaged index line ends the stream there
    (tmp_path / "rec" / "000001.png").unlink()
    with open(tmp_path / "rec" / "frames.jsonl", "a") as index:
        index.write("{not json\n" + json.dumps({"t": 9, "frame": 9, "file": "000000.png"}) + "\n")
    frames = list(read_frames(tmp_path / "rec"))
    assert len(frames) == 3 and frame_problem(frames[1]) == "no_depth"
    (tmp_path / "rec" / "header.json").write_text('{"format": "other"}')
    with pytest.raises(DepthRecordingError):
        read_header(tmp_path / "rec")


def test_sources_end_or_stop_without_raising(tmp_path):
    sim = SimulatedDepth(K, lambda i: np.full((240, 320), 1000 + i, np.uint16), frames=2)
    assert [sim.read().index, sim.read().index, sim.read()] == [0, 1, None]
    with DepthRecorder(tmp_path / "r", K, fps=30) as rec:
        rec.write(DepthFrame(np.ones((240, 320), np.uint16), K, 0.0))
    src = RecordedDepth(tmp_path / "r")
    assert src.read() is not None and src.read() is None


def test_realsense_without_a_camera_says_so():
    pytest.importorskip("pyrealsense2")
    with pytest.raises(DepthCameraError, match="no RealSense depth camera"):
        RealSenseDepth()


def test_compiled_kinematics_equal_the_dh_model():
    shape = BodyShape().scaled(1.07)
    rng = np.random.default_rng(3)
    lengths = np.array([shape.lengths()[n] for n in LENGTH_NAMES])
    t = TABLE
    for _ in range(5):
        q, root = rng.uniform(-1, 1, 20), rng.uniform(-1, 1, 3)
        out = np.zeros((len(JOINTS), 3))
        body_joints_kernel(
            q,
            root,
            lengths,
            shape.shoulder_width,
            shape.hip_width,
            t.rows,
            t.base0,
            t.base_sw,
            t.base_hw,
            t.parent,
            t.joint_frames,
            out,
        )
        np.testing.assert_allclose(out, joints(shape, q, root), atol=1e-12)


def test_renderer_draws_the_body_where_the_model_puts_it():
    shape, root = BodyShape(), np.array([0.0, -0.3, 2.5])
    depth, body = render_depth(K, [(shape, T_POSE, root)], faults=None)
    j = joints(shape, T_POSE, root)
    chest = j[JOINTS.index("center_torso")]
    u, v = (int(round(K.fx * chest[0] / chest[2] + K.cx)), int(round(K.fy * chest[1] / chest[2] + K.cy)))
    assert body[v, u]
    assert abs(depth[v, u] / 1000 - (chest[2] - shape.radius("torso"))) < 0.03
    hand = j[JOINTS.index("left_hand")]
    u = int(round(K.fx * hand[0] / hand[2] + K.cx))
    assert body[int(round(K.fy * hand[1] / hand[2] + K.cy)), u - 2]  # the left hand is on the image's right
    empty, nobody = render_depth(K, [], faults=None)
    assert not nobody.any() and (empty > 0).all()
    noisy, _ = render_depth(K, [(shape, T_POSE, root)], faults=SensorFaults(dropout=0.05))
    assert 0.03 < (noisy == 0).mean() < 0.2


def test_gng_nodes_cover_the_cloud_and_weigh_by_edges():
    rng = np.random.default_rng(0)
    blobs = np.concatenate([rng.normal([0, 0, 2], 0.05, (2000, 3)), rng.normal([0.6, 0, 2], 0.05, (2000, 3))])
    gng = GNGU(seed=1)
    gng.fit(blobs)
    nodes, weights, edges = gng.nodes()
    assert len(nodes) > 20
    assert (np.abs(nodes[:, 0]) < 0.2).any() and (np.abs(nodes[:, 0] - 0.6) < 0.2).any()
    counts = np.bincount(edges.ravel(), minlength=len(nodes))
    np.testing.assert_array_equal(weights, counts)
    near = np.min(np.linalg.norm(nodes[:, None] - blobs[None, ::20], axis=2), axis=1)
    assert np.median(near) < 0.05


def test_depth_pipeline_tracks_the_arms_of_a_generated_scene():
    scene = DepthScene(motion="raise_forward", frames=50, seed=2)
    pipe = DepthPersonPipeline(seed=2)
    pipe.foreground.set_background(scene.background())
    statuses, errors = [], []
    for f, q in scene.render():
        est = pipe.push(f)
        statuses.append(est.status)
        if est.status == "tracking" and f.index >= scene.tpose_frames:
            truth = joints(scene.shape, q, np.asarray(scene.root))
            errors.append(np.linalg.norm(est.joints[list(ARM_JOINTS)] - truth[list(ARM_JOINTS)], axis=1))
            assert est.angles.shape == (2, 4)
    assert statuses[0] == "calibrating" and statuses[-1] == "tracking"
    assert np.median(errors) < 0.08  # metres; bench/depth_skeleton.py measures the figure
    # nobody in front of the camera any more
    assert pipe.push(DepthFrame(scene.background(), K, 9.0)).status == "no_person"


def test_background_is_learnt_from_the_first_frames():
    pipe = DepthPersonPipeline()
    empty, _ = render_depth(K, [])
    statuses = [pipe.push(DepthFrame(empty, K, i / 30, i)).status for i in range(pipe.foreground.learn_frames + 1)]
    assert statuses[:-1] == ["learning_background"] * pipe.foreground.learn_frames
    assert statuses[-1] == "no_person"
    assert point_cloud(empty, K).shape[1] == 3


def test_bad_frames_while_tracking_keep_the_track_and_a_resized_camera_says_so():
    scene = DepthScene(motion="raise_forward", frames=24, seed=1)
    pipe = DepthPersonPipeline(seed=1)
    pipe.foreground.set_background(scene.background())
    frames = list(scene.render())
    for f, _ in frames[:-1]:
        pipe.push(f)
    assert pipe.calibrated
    before = (pipe.fitter.q.copy(), pipe.fitter.root.copy())
    small = DepthIntrinsics.default(160, 120)
    bad = {
        "no_depth": frame(np.zeros((240, 320), np.uint16)),  # the camera sends zeros
        "saturated": frame(np.full((240, 320), 65535, np.uint16)),
        "wrong_size": frame(np.full((120, 160), 2000, np.uint16)),
        # the camera came back at another resolution: its frames are whole, but not the background's size
        "resized": DepthFrame(np.full((120, 160), 2000, np.uint16), small, 0.0),
    }
    statuses = {name: pipe.push(f).status for name, f in bad.items()}
    assert statuses == {
        "no_depth": "no_depth",
        "saturated": "saturated",
        "wrong_size": "wrong_size",
        "resized": "wrong_size",
    }
    np.testing.assert_array_equal(pipe.fitter.q, before[0])
    np.testing.assert_array_equal(pipe.fitter.root, before[1])
    assert pipe.push(frames[-1][0]).status == "tracking"


def test_pixels_without_a_return_stay_zero_under_sensor_noise():
    # the people bench's baseline found a "person" at the camera: noise had turned no-return into 1-4 mm
    far_wall = Room(wall_z=6.0)  # beyond the sensor's range: those pixels have no return
    depth, _ = render_depth(K, [], far_wall, SensorFaults(dropout=0.0, edge_dropout=0.0), np.random.default_rng(3))
    assert (depth == 0).any() and ((depth == 0) | (depth > 300)).all()
