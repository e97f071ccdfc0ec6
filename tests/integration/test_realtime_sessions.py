"""Live sessions end to end: phones, displays, newest-only dropping, resume within the grace
period, results written as they happen, ending a session, clean shutdown, recording."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from integration.serverkit import (
    CAMERA,
    Deployment,
    DisplayRecorder,
    close_code,
    join,
    keypoints_message,
    recv,
    recv_until,
    send,
    stored_results,
    synthetic_stream,
)
from server.db.engine import make_engine, session_factory
from server.db.models import SessionSummary
from server.protocol.errors import CloseCode
from server.protocol.stream import read_stream
from server.realtime.estimation_link import realtime_pipeline


@pytest.fixture(scope="module")
def stream() -> tuple:
    return synthetic_stream("pose1")


def _play(ws, frames: list) -> list[dict]:
    """Send each frame after the previous one's ack (lockstep); return the feedback."""
    feedback = []
    for line in frames:
        send(ws, keypoints_message(line))
        while True:
            msg = recv(ws)
            if msg["type"] == "feedback":
                feedback.append(msg)
            if msg["type"] == "ack":
                assert msg["frame"] == line.frame and msg["dropped"] == []
                break
    return feedback


def test_phone_to_display_with_results_written_as_they_happen(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Live player")
    game = deployment.ada.session([person["id"]])
    display = DisplayRecorder(deployment.server, game)
    ws, welcome = join(
        deployment.server, game["players"][0]["join_code"], camera=stream[0].cameras[0].model_dump(exclude_none=True)
    )
    assert welcome["player"] == 0 and welcome["template"] == "pose1" and not welcome["resumed"]
    feedback = _play(ws, stream[1])
    statuses = [f["status"] for f in feedback]
    assert statuses[0] == "tracking" and statuses[-1] == "tracking"  # no T-pose gate (issue 15)
    deadline = time.monotonic() + 10
    while (
        not (stored := deployment.ada.get(f"/api/participants/{person['id']}").json()["calibration"])
        and time.monotonic() < deadline
    ):
        time.sleep(0.1)
    assert stored["units"] == "pixels" and stored["camera"]["id"] == "front"
    assert len(stored["upper_arm"]) == 2 and all(v > 0 for v in stored["upper_arm"])
    result = display.wait_for(lambda e: e["kind"] == "exercise_result")
    # The repetition ended (the movement came back to its start posture) while the phone is connected:
    rows = stored_results(deployment, game["id"], at_least=1)
    assert len(rows) == 1 and rows[0].participant_id == person["id"]
    assert rows[0].dtw_score == pytest.approx(result["data"]["dtw_score"])
    assert 0.0 <= rows[0].pose_accuracy <= 1.0 and rows[0].frames == result["data"]["frames"]
    assert rows[0].quality * 100 == pytest.approx(result["data"]["match"]) and result["data"]["match"] >= 50
    # the phone shows the count and the last match: its feedback carries them from then on
    assert feedback[0]["repetitions"] is None and feedback[-1]["repetitions"] == 1
    assert feedback[-1]["match"] == pytest.approx(result["data"]["match"], abs=0.05)
    kinds = [e["kind"] for e in display.events()]
    assert kinds[:2] == ["player_joined", "calibrated"]
    assert kinds.index("calibrated") < kinds.index("exercise_started") < kinds.index("exercise_result")
    seqs = [e["seq"] for e in display.events()]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    last = display.wait_snapshot(
        lambda s: (
            s["players"]
            and s["players"][0]["last_frame"]
            and s["players"][0]["last_frame"]["frame"] == stream[1][-1].frame
        )
    )["players"][0]
    assert last["exercises_done"] == 1 and last["status"] == "tracking"
    assert last["cameras"] == [{"id": "front", "primary": True, "connected": True, "mode": "keypoints"}]
    ws.close()
    display.close()


def test_newest_only_when_the_server_falls_behind(deployment: Deployment, stream: tuple) -> None:
    def slow_pipeline(template, seed, camera):
        real = realtime_pipeline(template, seed, camera)

        class Slow:
            def push(self, keypoints, t, world=None):
                time.sleep(0.02)  # an estimator slower than the phone's frame rate
                return real.push(keypoints, t, world)

            def recalibrate(self) -> None:
                real.recalibrate()

        return Slow()

    server = deployment.fresh_server(pipeline_factory=slow_pipeline)
    try:
        person = deployment.ada.participant("Burst player")
        game = deployment.ada.session([person["id"]])
        ws, _ = join(server, game["players"][0]["join_code"])
        frames = stream[1][:60]
        for line in frames:  # a burst, no waiting
            send(ws, keypoints_message(line))
        acked, dropped = [], []
        while len(acked) + len(dropped) < len(frames):
            msg = recv_until(ws, "ack")
            acked.append(msg["frame"])
            dropped += msg["dropped"]
            assert msg["dropped_total"] == len(dropped)
        assert sorted(acked + dropped) == [f.frame for f in frames]  # each frame accounted once
        assert dropped and acked[-1] == frames[-1].frame  # fell behind, kept the newest
        ws.close()
    finally:
        server.stop()


def test_a_phones_world_landmarks_reach_its_estimator(deployment: Deployment, stream: tuple) -> None:
    """On-phone mode sends the pose model's 3D landmarks (`world`); the live estimator gets them
    (its depth prior, issue 15) for the player it estimates, and nothing for a phone without them."""
    seen: list = []

    def recording_pipeline(template, seed, camera):
        real = realtime_pipeline(template, seed, camera)

        class Recording:
            def push(self, keypoints, t, world=None):
                seen.append(world)
                return real.push(keypoints, t, world)

            def recalibrate(self) -> None:
                real.recalibrate()

            @property
            def measured(self):
                return real.measured

        return Recording()

    server = deployment.fresh_server(pipeline_factory=recording_pipeline)
    try:
        game = deployment.ada.session([deployment.ada.participant("On-phone player")["id"]])
        ws, _ = join(server, game["players"][0]["join_code"])
        world = [[0.01 * j, -0.02 * j, 0.1] for j in range(17)]
        lines = stream[1][:4]
        with_world = [ln.model_copy(update={"people": [p.model_copy(update={"world": world}) for p in ln.people]})
                      for ln in lines[2:]]  # fmt: skip
        _play(ws, [*lines[:2], *with_world])  # the first two without world landmarks
        ws.close()
    finally:
        server.stop()
    mine = seen[-4:]  # the server warms each pipeline up first with frames of its own
    assert mine[:2] == [None, None]
    assert all(w is not None and w.shape == (17, 3) for w in mine[2:])
    assert mine[2][5].tolist() == world[5]


def test_phone_resumes_within_the_grace_period(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Resuming player")
    game = deployment.ada.session([person["id"]])
    code = game["players"][0]["join_code"]
    display = DisplayRecorder(deployment.server, game)
    ws, welcome = join(deployment.server, code)
    calibration = _play(ws, stream[1][:50])
    assert calibration[-1]["status"] == "tracking"
    ws.close()
    ws, again = join(deployment.server, code, resume_token=welcome["resume_token"])
    assert again["resumed"] is True and again["resume_token"] == welcome["resume_token"]
    after = _play(ws, stream[1][50:52])
    assert after[0]["status"] == "tracking"  # no new T-pose: the place was kept
    display.wait_for(lambda e: e["kind"] == "player_reconnected")
    ws.close()
    # Past the grace period (1 s in the tests) the player is gone; they never moved after the
    # T-pose, so nothing was a repetition and nothing is stored.
    display.wait_for(lambda e: e["kind"] == "player_left", timeout=10)
    assert stored_results(deployment, game["id"]) == []
    display.close()


def test_display_resumes_with_the_events_it_missed(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Watched player")
    game = deployment.ada.session([person["id"]])
    first = DisplayRecorder(deployment.server, game)
    ws, _ = join(deployment.server, game["players"][0]["join_code"])
    joined = first.wait_for(lambda e: e["kind"] == "player_joined")
    first.close()
    _play(ws, stream[1][:50])  # calibrates while no display is watching
    second = DisplayRecorder(deployment.server, game, last_seq=joined["seq"])
    assert second.subscribed["replayed"] >= 2
    calibrated = second.wait_for(lambda e: e["kind"] == "calibrated")
    assert calibrated["seq"] == joined["seq"] + 1
    ws.close()
    second.close()


def test_ending_a_session_closes_sockets_and_writes_the_summary(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Ending player")
    game = deployment.ada.session([person["id"]])
    code = game["players"][0]["join_code"]
    display = DisplayRecorder(deployment.server, game)
    ws, _ = join(deployment.server, code)
    _play(ws, stream[1])  # calibrated, one repetition, then still
    ended = deployment.ada.post(f"/api/sessions/{game['id']}/end").json()
    assert ended["status"] == "ended" and ended["ended_at"]
    assert recv_until(ws, "error")["code"] == "session_ended"
    assert close_code(ws) == CloseCode.SESSION_ENDED
    display.wait_for(lambda e: e["kind"] == "session_ended")
    display._thread.join(timeout=10)
    assert display.close_code == CloseCode.SESSION_ENDED
    rows = stored_results(deployment, game["id"])
    assert len(rows) == 1 and rows[0].frames > 0  # the repetition, stored when it ended
    summary = deployment.ada.get(f"/api/sessions/{game['id']}/summary").json()
    assert summary["exercises"] == 1 and summary["players"] == 1
    ws2, reply = join(deployment.server, code)
    assert reply["code"] == "session_ended" and close_code(ws2) == CloseCode.SESSION_ENDED


def test_ping_and_leave(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Leaving player")
    game = deployment.ada.session([person["id"]])
    ws, _ = join(deployment.server, game["players"][0]["join_code"])
    send(ws, {"type": "ping", "v": 1, "id": "p1"})
    assert recv_until(ws, "pong")["ref"] == "p1"
    _play(ws, stream[1])
    send(ws, {"type": "leave", "v": 1})
    assert close_code(ws) == CloseCode.NORMAL
    assert len(stored_results(deployment, game["id"], at_least=1)) == 1  # stored at once, session still open
    assert deployment.ada.get(f"/api/sessions/{game['id']}").json()["status"] == "open"


def test_clean_shutdown_keeps_the_results_summary_and_recording(
    deployment: Deployment, stream: tuple, tmp_path
) -> None:
    server = deployment.fresh_server(record_dir=tmp_path)
    consenting = deployment.ada.participant("Recorded", consent=True)
    private = deployment.ada.participant("Not recorded", consent=False)
    game = deployment.ada.session([consenting["id"], private["id"]])
    phones = [join(server, p["join_code"])[0] for p in game["players"]]
    for ws in phones:
        _play(ws, stream[1])
    server.stop()
    for ws in phones:
        assert recv_until(ws, "error")["code"] == "server_shutdown"
        assert close_code(ws) == CloseCode.GOING_AWAY
    assert len(stored_results(deployment, game["id"])) == 2
    with session_factory(make_engine(deployment.database_url))() as db:
        assert db.get(SessionSummary, game["id"]) is not None
    files = sorted(tmp_path.glob("*.jsonl"))
    assert len(files) == 1 and "player0" in files[0].name  # consent decides
    recorded = read_stream(files[0])
    assert recorded.header.cameras[0].id == CAMERA["id"] and not recorded.issues
    assert [f.frame for f in recorded.frames] == [f.frame for f in stream[1]]
    assert recorded.frames[5].people == stream[1][5].people


def test_replay_command_plays_a_stream_as_a_phone(deployment: Deployment, tmp_path, capsys) -> None:
    import argparse

    from server.commands import replay as replay_command
    from server.protocol.stream import write_stream

    header, frames = synthetic_stream("pose2", seed=3)
    path = tmp_path / "phone.jsonl"
    write_stream(path, header, frames[:40])
    person = deployment.ada.participant("Replayed")
    game = deployment.ada.session([person["id"]], template="pose2")
    parser = argparse.ArgumentParser(prog="taiso")
    replay_command.register(parser.add_subparsers(dest="command", required=True))
    url = deployment.server.ws + "/ws/capture"
    args = parser.parse_args(
        ["replay", str(path), "--url", url, "--code", game["players"][0]["join_code"], "--speed", "8"]
    )
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "sent 40, acknowledged" in out and "statuses: tracking" in out  # no T-pose gate (issue 15)
    bad = parser.parse_args(["replay", str(path), "--url", url, "--code", "000000"])
    assert bad.func(bad) == 1
    assert "join_code_unknown" in capsys.readouterr().err


def test_worker_processes_estimate_exactly_like_the_estimation_thread(deployment: Deployment, stream: tuple) -> None:
    pooled = deployment.fresh_server(estimation_processes=1)
    try:
        feedback, calibrations = [], []
        for server in (deployment.server, pooled):
            person = deployment.ada.participant("Pooled player")
            game = deployment.ada.session([person["id"]], seed=5)
            ws, _ = join(server, game["players"][0]["join_code"])
            feedback.append(_play(ws, stream[1][:60]))
            send(ws, {"type": "leave", "v": 1})
            assert close_code(ws) == CloseCode.NORMAL
            url = f"/api/participants/{person['id']}"
            deadline = time.monotonic() + 10
            while not deployment.ada.get(url).json()["calibration"] and time.monotonic() < deadline:
                time.sleep(0.1)
            calibrations.append(deployment.ada.get(url).json()["calibration"])
        assert [f["status"] for f in feedback[0]].count("tracking") > 5
        assert feedback[0] == feedback[1]  # same seed, same pipeline code: same angles
        assert calibrations[0] and calibrations[0] == calibrations[1]
    finally:
        pooled.stop()


def test_two_worker_lanes_serve_four_players_at_once(deployment: Deployment, stream: tuple) -> None:
    """Each worker process takes its own players' frames independently (one lane per worker):
    four phones in lockstep on two workers all get every frame estimated, none dropped."""
    pooled = deployment.fresh_server(estimation_processes=2)
    try:
        people = [deployment.ada.participant(f"Lane player {i}") for i in range(4)]
        game = deployment.ada.session([p["id"] for p in people], seed=3)
        phones = [join(pooled, slot["join_code"])[0] for slot in game["players"]]
        with ThreadPoolExecutor(len(phones)) as pool:
            feedback = list(pool.map(lambda ws: _play(ws, stream[1][:60]), phones))
        hub = pooled.app.state.hub
        (live,) = [s for s in hub.live.values() if s.id == game["id"]]
        assert len({live.lanes.lane(feed) for feed in live.feeds.values()}) == 2
        for ws in phones:
            ws.close()
        for player in feedback:  # lockstep: the last frame's feedback follows its ack
            assert [f["frame"] for f in player] == [line.frame for line in stream[1][:59]]
            assert [f["status"] for f in player].count("tracking") > 5
    finally:
        pooled.stop()


def test_recalibrate_prompts_a_new_t_pose_and_keeps_tracking(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Recalibrating player")
    game = deployment.ada.session([person["id"]])
    ws, _ = join(deployment.server, game["players"][0]["join_code"])
    assert _play(ws, stream[1][:50])[-1]["status"] == "tracking"
    send(ws, {"type": "recalibrate", "v": 1})
    send(ws, keypoints_message(stream[1][50]))
    prompt = recv_until(ws, "calibration")
    assert prompt["prompt"] == "t_pose" and prompt["progress"] < 0.1
    assert recv_until(ws, "feedback")["status"] == "tracking"  # guidance, not a gate (issue 15)
    ws.close()


def test_a_player_who_left_can_join_again_afresh(deployment: Deployment, stream: tuple) -> None:
    person = deployment.ada.participant("Returning player")
    game = deployment.ada.session([person["id"]])
    code = game["players"][0]["join_code"]
    display = DisplayRecorder(deployment.server, game)
    ws, _ = join(deployment.server, code)
    _play(ws, stream[1][:60])
    send(ws, {"type": "leave", "v": 1})
    assert close_code(ws) == CloseCode.NORMAL
    ws, welcome = join(deployment.server, code)
    assert welcome["resumed"] is False
    feedback = _play(ws, stream[1][:60])
    assert feedback[0]["status"] == "tracking" and feedback[-1]["status"] == "tracking"
    left = display.wait_for(lambda e: e["kind"] == "player_left")
    rejoined = display.wait_for(lambda e: e["kind"] == "player_joined" and e["seq"] > left["seq"])
    display.wait_for(lambda e: e["kind"] == "calibrated" and e["seq"] > rejoined["seq"])
    ws.close()
    display.close()


def test_limbs_measured_without_a_tpose_are_stored_at_the_end_and_used_next_time(deployment: Deployment) -> None:
    from server.estimation import synthetic
    from server.estimation.templates import load_template

    cam = synthetic.Camera(id="front")
    rendered = synthetic.render(load_template("arms_up").angles, [cam], noise_px=1.0, seed=5)
    frames = synthetic.to_stream([rendered], [cam])[1]
    person = deployment.ada.participant("Never a T-pose")
    game = deployment.ada.session([person["id"]])
    ws, _ = join(deployment.server, game["players"][0]["join_code"], camera=cam.info().model_dump(exclude_none=True))
    feedback = _play(ws, frames)
    assert all(f["status"] == "tracking" for f in feedback)  # from the first frame, no T-pose
    assert deployment.ada.get(f"/api/participants/{person['id']}").json()["calibration"] is None
    deployment.ada.post(f"/api/sessions/{game['id']}/end")
    assert recv_until(ws, "error")["code"] == "session_ended"
    stored = deployment.ada.get(f"/api/participants/{person['id']}").json()["calibration"]
    assert stored["source"] == "stream" and stored["units"] == "pixels"
    assert 0.6 < stored["forearm"][0] / stored["upper_arm"][0] < 1.0
    again = deployment.ada.session([person["id"]])
    ws, welcome = join(
        deployment.server, again["players"][0]["join_code"], camera=cam.info().model_dump(exclude_none=True)
    )
    assert welcome["type"] == "welcome"
    assert _play(ws, frames[:10])[0]["status"] == "tracking"  # with the stored proportions
    ws.close()
