"""The room engine: lifecycle, paused players, staff pause, bad input, the hub's view, the registry."""

import json
import math
from datetime import UTC, datetime
from types import SimpleNamespace

import numpy as np
import pytest

from server.db.results import ExerciseOutcome
from server.estimation.pipeline import PoseEvent
from server.estimation.poses import REST
from server.games.engine import CALIBRATION_WAIT_S, FUTURE_RESYNC, GameConfigError, GameRoom, Phase
from server.games.registry import ROOM_FACTORIES, make_room
from server.games.rhythm import RhythmRoom, RhythmSettings
from server.games.room import PlayerInfo, PoseInput
from server.games.simulation import Bots, Simulation, held_angles
from server.i18n import catalogue
from server.protocol.messages import CORE_EVENT_KINDS, FrameRef, RoomEvent, Snapshot, dump

CHART = ("arms_up", "left_up", "right_up", "arms_side")


def follower(room, slot, now):
    track = getattr(room, "tracks", {}).get(slot)
    if track is None or room.phase is not Phase.PLAY:
        return REST
    for gate in track.gates[: track.spawned]:
        to_arrival = (gate.arrive_beat - track.beat) * 60.0 / track.tempo
        if to_arrival >= -0.5:
            return gate.pose if to_arrival <= 1.6 else REST
    return REST


def rhythm(players=(0,), gates=4, rounds=1):
    room = RhythmRoom(RhythmSettings(gates=gates, chart=CHART[:gates], rounds=rounds))
    sim = Simulation(room)
    for slot in players:
        sim.join(slot)
    return room, sim, Bots(sim, {slot: follower for slot in players})


def pose_input(slot, t, pose="arms_up", frame=0, status="tracking"):
    ev = PoseEvent(t, status, 1.0, held_angles(pose), None, pose, 0.99)
    return PoseInput(slot, FrameRef(camera="cam0", frame=frame, t=t), ev)


def test_lifecycle_lobby_calibration_countdown_play_results_finished():
    room, sim, bots = rhythm(rounds=2)
    assert room.phase is Phase.LOBBY or room.phase is Phase.CALIBRATION
    bots.run(bots.calibrate(0.0), 90.0)
    phases = [e.data["phase"] for e in sim.kinds("phase_changed")]
    assert phases == ["calibration", "countdown", "play", "results", "countdown", "play", "results", "finished"]
    assert [e.data["seconds"] for e in sim.kinds("countdown")][:3] == [3, 2, 1]
    assert [e.data["round"] for e in sim.kinds("round_result", 0)] == [1, 2]
    assert all(e.data["cleared"] for e in sim.kinds("round_result", 0))
    assert len(sim.outcomes) == 2 * len(CHART)


def test_every_message_code_the_games_emit_is_in_both_catalogues():
    room, sim, bots = rhythm()
    t = bots.run(bots.calibrate(0.0), 12.0)
    room.pause(t)
    room.on_disconnect(0, t)
    room.on_pose(pose_input(7, t), t)
    bots.run(t, t + 5.0)
    room.on_reconnect(0, t + 5.0)
    room.resume(t + 5.0)
    bots.run(t + 5.0, 60.0)
    codes = {e.data[key] for e in sim.events for key in ("message", "code") if key in e.data}
    assert {"game.paused.staff", "game.error.unknown_player", "game.round.cleared"} <= codes
    for lang in ("en", "ja"):
        assert codes <= set(catalogue(lang)), codes - set(catalogue(lang))


def test_a_dropped_and_resumed_phone_pauses_only_that_players_track():
    room, sim, bots = rhythm(players=(0, 1))
    t = bots.run(bots.calibrate(0.0), 10.0)
    assert room.phase is Phase.PLAY
    beat1 = room.tracks[1].beat
    room.on_disconnect(1, t)
    t = bots.run(t, t + 10.0, slots=[0])
    assert sim.kinds("player_paused", 1)[0].data["reason"] == "disconnected"
    assert room.tracks[1].beat - beat1 < 0.2 and room.tracks[0].beat > 10  # player 0 went on
    assert not sim.kinds("room_paused")
    room.on_reconnect(1, t)
    bots.run(t, 80.0)
    assert sim.kinds("player_resumed", 1)
    results = {e.slot: e.data for e in sim.kinds("round_result")}
    assert results[0]["cleared"] and results[1]["cleared"]


def test_a_player_who_is_not_seen_is_paused_and_comes_back():
    room, sim, bots = rhythm()
    t = bots.run(bots.calibrate(0.0), 10.0)
    sim.until(t + 5.0)  # no frames for 5 s, the phone still connected
    assert sim.kinds("player_paused", 0)[0].data["reason"] == "not_seen" and sim.kinds("room_paused")
    bots.run(t + 5.0, 70.0)
    assert sim.kinds("room_resumed") and sim.kinds("round_result", 0)[0].data["cleared"]


def test_staff_pause_freezes_the_round_and_resume_counts_down():
    room, sim, bots = rhythm()
    t = bots.run(bots.calibrate(0.0), 10.0)
    room.pause(t)
    play_time = room.play_time
    t = bots.run(t, t + 30.0)
    assert room.play_time - play_time < 0.1 and sim.kinds("room_paused")[0].data["by"] == "staff"
    room.resume(t)
    t = bots.run(t, t + 2.0)
    assert room.play_time - play_time < 0.1 and room.snapshot(t)[1]["countdown"] > 0  # resuming in 3 s
    bots.run(t, 90.0)
    assert sim.kinds("round_result", 0)[0].data["cleared"]


def test_a_player_who_never_calibrates_does_not_stop_the_others():
    room, sim, bots = rhythm(players=(0, 1))
    t = bots.calibrate(0.0, slots=[0])
    for second in range(int(t), int(t) + 80):
        bots.run(second, second + 1, slots=[0])
        bots.calibrate(second, slots=[1])
    assert sim.kinds("sitting_out", 1) and sim.kinds("round_started")[0].data["players"] == [0]
    assert sim.kinds("round_started")[0].data["at"] >= CALIBRATION_WAIT_S
    assert sim.kinds("round_result", 0)[0].data["cleared"] and not sim.kinds("round_result", 1)


def test_bad_input_is_reported_and_ignored():
    room, sim, bots = rhythm(players=(0, 1))
    t = bots.run(bots.calibrate(0.0), 8.0)
    last = room.seats[0].last_t
    room.on_pose(pose_input(9, t), t)  # not in the room
    room.on_pose(pose_input(0, last - 2.0, status="bad_input"), t)  # the pipeline's own report: shown
    assert room.seats[0].status == "bad_input" and room.seats[0].last_t == last
    room.on_pose(pose_input(0, last - 1.0, frame=1), t)  # out of order
    room.on_pose(pose_input(0, last + 3600.0, frame=2), t)  # an hour in the future
    room.on_pose(pose_input(0, math.nan, frame=3), t)
    room.on_pose(PoseInput(0, FrameRef(camera="cam0", frame=4, t=last + 0.01), object()), t)
    room.on_pose(pose_input(0, last + 0.02, status="dancing"), t)
    broken = PoseEvent(last + 0.03, "tracking", "half", np.full((2, 4), np.nan), None, "jumping", math.inf)
    room.on_pose(PoseInput(0, FrameRef(camera="cam0", frame=5, t=last + 0.03), broken), t)
    room.advance(math.nan)
    room.on_disconnect(42, t)
    room.on_leave(42, t)
    sim.until(t)
    codes = [e.data["code"] for e in sim.kinds("input_rejected")]
    assert codes == [
        "game.error.unknown_player",
        "game.error.pose_out_of_order",
        "game.error.pose_from_future",
        "game.error.bad_pose_event",
        "game.error.bad_clock",
        "game.error.unknown_player",
    ]
    assert room.seats[0].rejected["bad_pose_event"] == 3 and room.unknown_inputs == 3
    assert room.seats[0].pose is None  # the broken event's pose and angles were not taken
    bots.run(t, 60.0)  # the game goes on for both
    assert all(e.data["cleared"] for e in sim.kinds("round_result"))


def test_a_clock_that_jumps_ahead_for_good_is_followed_after_a_few_frames():
    """A burst after a network stall (or a phone clock reset) puts every later frame 'in the
    future' of the last accepted one: after FUTURE_RESYNC frames the room follows the new clock
    instead of rejecting the player for the rest of the session."""
    room, sim, bots = rhythm(players=(0,))
    t = bots.run(bots.calibrate(0.0), 8.0)
    last = room.seats[0].last_t
    jumped = [last + 5.0 + i / 30 for i in range(10)]
    for i, ti in enumerate(jumped):
        room.on_pose(pose_input(0, ti, frame=1000 + i), t + i / 30)
    assert room.seats[0].rejected["pose_from_future"] == FUTURE_RESYNC - 1
    assert room.seats[0].last_t == jumped[-1]
    room.on_pose(pose_input(0, last + 3600.0, frame=2000), t + 0.5)  # one odd frame is still dropped
    assert room.seats[0].last_t == jumped[-1]


def test_rejections_are_rate_limited():
    room, sim, _ = rhythm()
    for i in range(300):
        room.on_pose(pose_input(5, i / 30), i / 30)
    sim.until(10.0)
    assert 1 < len(sim.kinds("input_rejected")) <= 3 and room.unknown_inputs == 300


def test_a_room_with_no_players_just_waits():
    room = RhythmRoom()
    for now in np.arange(0.0, 600.0, 7.3):
        room.advance(float(now))
    players, state = room.snapshot(600.0)
    assert players == [] and state["phase"] == "lobby"
    room.dispose(601.0)
    events, outcomes = room.take()
    assert outcomes == [] and [e.kind for e in events] == ["phase_changed"]


def test_a_leaving_player_ends_their_round_and_the_others_go_on():
    room, sim, bots = rhythm(players=(0, 1))
    t = bots.run(bots.calibrate(0.0), 14.0)
    room.on_leave(1, t)
    bots.run(t, 60.0, slots=[0])
    assert sim.kinds("player_left", 1) and sim.kinds("round_result", 0)[0].data["cleared"]
    room.on_pose(pose_input(1, 61.0), 61.0)
    sim.until(61.0)
    assert sim.kinds("input_rejected", 1)[-1].data["code"] == "game.error.player_left"


def test_a_long_gap_in_the_clock_is_skipped_not_replayed():
    room, sim, bots = rhythm()
    t = bots.run(bots.calibrate(0.0), 10.0)
    ticks = room.ticks
    room.advance(t + 10_000.0)
    assert room.ticks - ticks <= 61


def test_a_room_numbers_every_event_and_stores_outcomes():
    live = make_room("rhythm", session_id=5, seed=1, options={"gates": 2, "chart": CHART[:2], "rounds": 1})
    live.epoch = datetime(2026, 1, 1, tzinfo=UTC)
    sim = Simulation(live, collect=False)  # drive the room, read it as the hub does
    live.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
    bots = Bots(sim, {0: follower})
    bots.run(bots.calibrate(0.0), 40.0)
    out = live.drain()
    players, state = live.state(40.0)
    assert players[0].participant == "Hana" and state["phase"] == "finished"
    for kind, slot, data in out.events:  # every numbered room event is valid for the protocol
        RoomEvent(seq=1, kind=kind, player=slot, data=data)
    kinds = {kind for kind, _, _ in out.events}  # every kind goes to the numbered stream, the game's too
    assert {"player_joined", "calibrated", "exercise_result", "round_result", "gate_passed"} <= kinds
    assert kinds - CORE_EVENT_KINDS
    snapshot = Snapshot(session=5, seq=1, t=40.0, game=live.game, players=players, game_state=state)
    assert json.loads(dump(snapshot))["game_state"]["phase"] == "finished"  # strict JSON, as the hub sends it
    game_kinds = [e["kind"] for e in state["events"]]
    assert "round_result" in game_kinds and "gate_passed" in game_kinds
    assert [e["game_seq"] for e in state["events"]] == sorted({e["game_seq"] for e in state["events"]})
    assert len(out.outcomes) == 2 and all(isinstance(o, ExerciseOutcome) for o in out.outcomes)
    assert out.outcomes[0].session_id == 5 and out.outcomes[0].participant_id == 100
    assert out.outcomes[0].started_at > live.epoch and out.outcomes[0].template == CHART[0]


def test_registry_and_factories():
    live = ROOM_FACTORIES["whack_a_mole"](SimpleNamespace(id=3, seed=2, template=None))
    assert isinstance(live, GameRoom) and live.game == "whack_a_mole"
    assert ROOM_FACTORIES["rhythm"](SimpleNamespace(id=4, seed=0)).game == "rhythm"
    for game, options, code in [
        ("chess", None, "game.error.unknown_game"),
        ("rhythm", {"speed": 3}, "game.error.unknown_option"),
        ("rhythm", {"tempo_bpm": 1000}, "game.error.tempo"),
        ("whack_a_mole", {"tempo_bpm": 0}, "game.error.tempo"),
        ("whack_a_mole", {"holes": [(5, 5)], "moles": 1}, "game.error.holes"),
    ]:
        with pytest.raises(GameConfigError) as err:
            make_room(game, 1, options=options)
        assert err.value.code == code


def test_a_sync_result_becomes_a_stored_outcome():
    from server.db.results import SyncOutcome
    from server.estimation.poses import REST
    from server.games.whack_a_mole import COLUMN_POSES, ROW_POSES

    def partner(room, slot, now):
        mole = room.moles[-1] if room.moles and room.moles[-1].result is None else None
        if room.phase is not Phase.PLAY or mole is None or room.pair is None or now - mole.popped_at < 0.8:
            return REST
        return COLUMN_POSES[mole.col] if slot == room.pair[0].slot else ROW_POSES[mole.row]

    live = make_room("whack_a_mole", session_id=9, seed=0, options={"moles": 2, "rounds": 1})
    sim = Simulation(live, collect=False)
    live.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
    live.on_join(PlayerInfo(1, 101, "Kenji"), 0.0)
    bots = Bots(sim, {0: partner, 1: partner})
    bots.run(bots.calibrate(0.0), 60.0)
    syncs = [o for o in live.drain().outcomes if isinstance(o, SyncOutcome)]
    assert len(syncs) == 1 and (syncs[0].participant_a, syncs[0].participant_b) == (100, 101)
    assert syncs[0].session_id == 9 and syncs[0].round == 1


def test_the_first_phone_waits_for_the_sessions_other_players():
    """Tracking starts at the first frame (no T-pose), so the first player is ready at once; the
    round waits for the session's other players (up to CALIBRATION_WAIT_S), not for no one."""
    room = RhythmRoom(RhythmSettings(gates=2, chart=CHART[:2], rounds=1))
    room.expected_players = 2
    sim = Simulation(room)
    sim.join(0)
    bots = Bots(sim, {0: follower, 1: follower})
    t = bots.calibrate(0.0, slots=[0])
    bots.run(t, t + 5.0, slots=[0])
    assert not sim.kinds("round_started")  # player 1 has not joined yet
    sim.join(1)
    t = bots.calibrate(t + 5.0, slots=[1])
    bots.run(t, t + 10.0)
    assert sim.kinds("round_started")[0].data["players"] == [0, 1]


def test_a_player_who_never_joins_is_waited_for_only_so_long():
    room = RhythmRoom(RhythmSettings(gates=2, chart=CHART[:2], rounds=1))
    room.expected_players = 2
    sim = Simulation(room)
    sim.join(0)
    bots = Bots(sim, {0: follower})
    t = bots.calibrate(0.0, slots=[0])
    bots.run(t, t + CALIBRATION_WAIT_S + 10.0, slots=[0])
    started = sim.kinds("round_started")
    assert started and started[0].data["players"] == [0] and started[0].data["at"] >= CALIBRATION_WAIT_S


def test_live_rooms_know_the_sessions_players():
    live = SimpleNamespace(id=1, seed=0, options=None, players={0: None, 1: None, 2: None})
    assert ROOM_FACTORIES["rhythm"](live).expected_players == 3
