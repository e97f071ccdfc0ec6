"""Two-player whack-a-mole: coordinated players hit moles, uncoordinated ones do not; drop-outs pause."""

import json

from server.estimation.poses import REST
from server.games.engine import Phase
from server.games.simulation import Bots, Simulation, still
from server.games.whack_a_mole import COLUMN_POSES, ROW_POSES, MoleSettings, WhackAMoleRoom

HOLES = ((0, 0), (1, 2), (2, 1), (0, 1), (2, 2))


def partner(delay_s: float = 0.8, until_s: float = 1e9):
    """Looks at the mole and, `delay_s` after it popped, makes their pose (until `until_s` after)."""

    def policy(room, slot, now):
        mole = room.moles[-1] if room.moles and room.moles[-1].result is None else None
        if room.phase is not Phase.PLAY or mole is None or room.pair is None:
            return REST
        if not delay_s <= now - mole.popped_at <= until_s:
            return REST
        return COLUMN_POSES[mole.col] if slot == room.pair[0].slot else ROW_POSES[mole.row]

    return policy


def setup(policies, moles=5, seed=0, calibrate=True):
    room = WhackAMoleRoom(MoleSettings(moles=moles, holes=HOLES[:moles], rounds=1), seed=seed)
    sim = Simulation(room)
    for slot in sorted(policies):
        sim.join(slot)
    bots = Bots(sim, policies, seed=seed)
    return room, sim, bots, bots.calibrate(0.0) if calibrate else 0.0


def test_two_coordinated_players_hit_every_mole():
    room, sim, bots, t = setup({0: partner(0.8), 1: partner(1.2)})
    bots.run(t, 70.0)
    assert len(sim.kinds("mole_hit")) == len(HOLES) and not sim.kinds("mole_hid")
    reactions = [e.data["reaction_s"] for e in sim.kinds("mole_hit")]
    assert all(1.2 < r < 4.0 for r in reactions)
    result = {e.slot: e.data for e in sim.kinds("round_result")}
    assert result[0]["cleared"] and result[0]["role"] == "column" and result[1]["role"] == "row"
    assert result[0]["reaction_s"] < result[1]["reaction_s"]  # player one moved first
    # each mole is an exercise for both players, against the pose each had to make
    templates = sorted((o.slot, o.template) for o in sim.outcomes)
    expected = sorted([(0, COLUMN_POSES[c]) for _, c in HOLES] + [(1, ROW_POSES[r]) for r, _ in HOLES])
    assert templates == expected
    assert all(o.reaction_time_s is not None and o.pose_accuracy is not None for o in sim.outcomes)
    sync = sim.kinds("sync_result")[0].data
    assert sync["correlation"] > 0.5 and 0 < sync["lag_s"] <= 1.0  # player two moves a bit later
    assert room.phase is Phase.FINISHED
    json.dumps([e.data for e in sim.events] + [room.snapshot(70.0)[1]], allow_nan=False)  # plain JSON


def test_players_who_are_right_but_not_together_hit_nothing():
    early, late = partner(0.5, until_s=2.2), partner(3.5)
    room, sim, bots, t = setup({0: early, 1: late}, moles=3)
    bots.run(t, 60.0)
    assert not sim.kinds("mole_hit") and len(sim.kinds("mole_hid")) == 3
    result = sim.kinds("round_result", 0)[0].data
    assert not result["cleared"] and result["message"] == "game.round.keep_going"
    assert room.up_beats > MoleSettings().up_beats  # moles stay up longer after misses


def test_one_player_alone_cannot_hit():
    _, sim, bots, t = setup({0: partner(0.5), 1: still}, moles=2)
    bots.run(t, 40.0)
    assert not sim.kinds("mole_hit") and len(sim.kinds("mole_hid")) == 2


def test_a_dropped_phone_pauses_the_game_and_its_return_resumes_it():
    room, sim, bots, t = setup({0: partner(0.8), 1: partner(1.0)}, moles=3)
    t = bots.run(t, 5.5)  # the first mole is up
    assert room.phase is Phase.PLAY and room.moles
    beat = room.beat
    room.on_disconnect(1, t + 0.05)
    t = bots.run(t, t + 20.0, slots=[0])  # player two's phone is gone for 20 s
    sim.until(t)
    paused = sim.kinds("player_paused", 1)
    assert paused[0].data["reason"] == "disconnected" and sim.kinds("room_paused")
    assert room.beat - beat < 0.2  # the mole waited
    room.on_reconnect(1, t)
    bots.run(t, t + 60.0)
    assert sim.kinds("player_reconnected", 1) and sim.kinds("player_resumed", 1) and sim.kinds("room_resumed")
    assert len(sim.kinds("mole_hit")) == 3 and room.phase is Phase.FINISHED


def test_a_third_player_is_turned_away_and_the_pair_plays_on():
    room, sim, bots, t = setup({0: partner(0.8), 1: partner(1.0)}, moles=2)
    sim.join(2)
    assert [e.data["code"] for e in sim.kinds("input_rejected", 2)] == ["game.error.room_full"]
    assert 2 not in room.seats
    bots.run(t, 40.0)
    assert len(sim.kinds("mole_hit")) == 2


def test_a_partner_who_never_calibrates_keeps_the_game_waiting_with_a_call_for_help():
    room, sim, bots, _ = setup({0: partner(), 1: partner()}, calibrate=False)
    bots.calibrate(0.0, slots=[0, 1])
    for second in range(1, 80):  # player one tracks, player two never finishes the T-pose
        bots.run(second, second + 1, slots=[0])
        bots.calibrate(second, slots=[1])
    assert room.phase is Phase.CALIBRATION
    help_calls = sim.kinds("help_needed")
    assert help_calls and help_calls[0].data["players"] == [1]
    assert help_calls[0].data["message"] == "game.calibration.slow"
