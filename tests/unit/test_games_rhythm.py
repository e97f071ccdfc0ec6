"""The rhythm game in closed-loop simulations: on-time poses clear the round, a still player does not."""

import json

import pytest

from server.estimation.pipeline import PoseEvent
from server.estimation.poses import REST
from server.games.engine import GameConfigError, Phase
from server.games.rhythm import LANES, MAX_BPM, RhythmRoom, RhythmSettings
from server.games.simulation import Bots, Simulation, calibration_events, held_angles, still

CHART = ("left_up", "arms_up", "right_up", "arms_side", "arms_forward", "arms_up")


def follower(lead_s: float = 1.6, tail_s: float = 0.5):
    """Looks at the next gate, holds its pose from `lead_s` before it reaches the ball to `tail_s` after."""

    def policy(room, slot, now):
        track = room.tracks.get(slot)
        if track is None or room.phase is not Phase.PLAY:
            return REST
        for gate in track.gates[: track.spawned]:
            to_arrival = (gate.arrive_beat - track.beat) * 60.0 / track.tempo
            if to_arrival >= -tail_s:
                return gate.pose if to_arrival <= lead_s else REST
        return REST

    return policy


def play(policies, settings=None, seconds=60.0, seed=0):
    room = RhythmRoom(settings or RhythmSettings(gates=len(CHART), chart=CHART, rounds=1), seed=seed)
    sim = Simulation(room)
    for slot in policies:
        sim.join(slot)
    bots = Bots(sim, policies, seed=seed)
    t = bots.calibrate(0.0)
    bots.run(t, seconds)
    return room, sim


def test_a_player_who_performs_the_right_poses_on_time_clears_the_round():
    room, sim = play({0: follower()})
    (result,) = sim.kinds("round_result", 0)
    assert result.data["cleared"] and result.data["passed"] == len(CHART) and result.data["missed"] == 0
    assert [e.data["pose"] for e in sim.kinds("gate_passed", 0)] == list(CHART)
    assert all(abs(e.data["offset_s"]) < 2.0 for e in sim.kinds("gate_passed", 0))
    # every gate is also an exercise, scored against its pose template
    assert [o.template for o in sim.outcomes] == list(CHART)
    assert all(o.pose_accuracy > 0.8 and o.reaction_time_s is not None for o in sim.outcomes)
    assert all(0 < o.quality <= 1 and o.frames > 30 for o in sim.outcomes)
    assert room.phase is Phase.FINISHED and sim.kinds("game_over")
    assert result.data["tempo_bpm"] == 60.0  # no misses: no slowing down
    json.dumps([e.data for e in sim.events] + [room.snapshot(60.0)[1]], allow_nan=False)  # plain JSON


def test_a_still_player_does_not_clear_and_the_game_gets_gentler():
    room, sim = play({0: still})
    (result,) = sim.kinds("round_result", 0)
    assert not result.data["cleared"] and result.data["passed"] == 0
    assert result.data["message"] == "game.round.keep_going"
    changes = sim.kinds("difficulty_changed", 0)
    assert changes and all(e.data["message"] == "game.rhythm.slower" for e in changes)
    assert 0.7 * 60 <= result.data["tempo_bpm"] < 60 and 0.8 < result.data["window_s"] <= 1.6
    assert room.seats[0].points >= 0  # nothing is ever taken away
    # the still player's moves are still exercises, and score worse than the follower's
    _, good = play({0: follower()})
    assert sum(o.dtw_score for o in sim.outcomes) > sum(o.dtw_score for o in good.outcomes)


def test_the_wrong_pose_on_time_does_not_pass():
    wrong = {p: LANES[(LANES.index(p) + 1) % len(LANES)] for p in LANES}

    def mistaken(room, slot, now):
        pose = follower()(room, slot, now)
        return wrong.get(pose, pose)

    _, sim = play({0: mistaken})
    assert sim.kinds("round_result", 0)[0].data["passed"] == 0


def test_flicker_does_not_move_the_ball():
    """Classified poses that flicker frame by frame (as at a transition) never hold a lane."""
    room = RhythmRoom(RhythmSettings(gates=len(CHART), chart=CHART, rounds=1))
    sim = Simulation(room)
    sim.join(0)
    angles = {p: held_angles(p) for p in (REST, *LANES)}
    events = calibration_events(1.0)
    for i in range(30, 30 * 30):
        pose = CHART[(i // 60) % len(CHART)] if i % 2 else REST
        events.append(PoseEvent(i / 30, "tracking", 1.0, angles[pose], None, pose, 0.99))
    sim.feed({0: events})
    assert room.phase is Phase.PLAY and room.tracks[0].spawned >= 4
    assert not sim.kinds("gate_passed", 0)
    assert all(e.data["pose"] in (None, REST) for e in sim.kinds("pose_changed", 0))


def test_two_players_side_by_side_and_a_random_chart_is_seeded():
    settings = RhythmSettings(gates=4, rounds=1)
    room_a, sim_a = play({0: follower(), 1: still}, settings, seconds=40.0, seed=7)
    room_b, _ = play({0: follower(), 1: still}, settings, seconds=40.0, seed=7)
    assert [g.pose for g in room_a.tracks[0].gates] == [g.pose for g in room_b.tracks[0].gates]
    results = {e.slot: e.data for e in sim_a.kinds("round_result")}
    assert results[0]["cleared"] and not results[1]["cleared"]


@pytest.mark.parametrize("bpm", [0, 1000, -5, float("nan"), "fast"])
def test_a_tempo_out_of_range_is_a_documented_error(bpm):
    with pytest.raises(GameConfigError) as err:
        RhythmRoom(RhythmSettings(tempo_bpm=bpm))
    assert err.value.code == "game.error.tempo"


def test_a_bad_tempo_during_play_is_rejected_and_play_goes_on():
    room = RhythmRoom(RhythmSettings(gates=len(CHART), chart=CHART, rounds=1))
    sim = Simulation(room)
    sim.join(0)
    bots = Bots(sim, {0: follower()})
    t = bots.run(bots.calibrate(0.0), 8.0)
    room.set_tempo(1000, t)
    room.set_tempo(0, t)
    sim.until(t)
    assert [e.data["code"] for e in sim.kinds("input_rejected")] == ["game.error.tempo"]  # rate limited
    room.set_tempo(MAX_BPM, t)
    assert room.tracks[0].tempo == MAX_BPM
    room.set_tempo(60, t)
    bots.run(t, 60.0)
    assert sim.kinds("round_result", 0)[0].data["cleared"]


@pytest.mark.parametrize("bad", [dict(gates=0), dict(rounds=0), dict(chart=("arms_up", "jump")), dict(window_s=5.0)])
def test_other_bad_settings_are_documented_errors(bad):
    with pytest.raises(GameConfigError) as err:
        RhythmRoom(RhythmSettings(**bad))
    assert err.value.code.startswith("game.error.")
