"""The boccia room on the simulated court: whole games, turns and points, and every bad input.

Players are `Throwers` (synthetic swings through the real gesture reader); the court is the real
RobotCourt (tracker, navigator, aiming) on the simulated world, camera and Bluetooth link. Throw
targets are offsets from the jack as the room measured it, far enough apart that the points can be
checked by hand.
"""

import copy
import json
import math
import re

import pytest

from server.games.boccia import BocciaRoom, BocciaSettings, ball_names, simulated_court
from server.games.boccia_rules import Side
from server.games.engine import GameConfigError, Phase
from server.games.registry import make_room
from server.games.robots.camera import CameraFault
from server.games.simulation import Simulation, Throwers
from server.i18n import LANGUAGES, catalogue

JACK = (2.0, 1.2)


def throw_to(plan):
    """An aim policy: plan[(side, k)] = offset from the jack for that side's k-th ball (jack: "jack")."""

    def aim(room, slot):
        turn, end = room.turn, room.end
        if turn.jack:
            strength, angle = room.throw_towards("jack", plan.get("jack", JACK))
        else:
            k = end.rules.thrown[turn.side] + 1
            jack = end.rules.layout.jack
            dx, dy = plan.get((str(turn.side), end.number, k), (0.0, -0.3 if turn.side is Side.RED else 0.3))
            robot = turn.robot or f"{turn.side}{k}"  # None while no ball of the side can roll
            strength, angle = room.throw_towards(robot, (jack[0] + dx, jack[1] + dy))
        return strength, angle, "right"

    return aim


_CALIBRATED: dict[tuple, tuple] = {}


def setup(players=2, ends=1, balls=1, seed=3, plan=None, **settings):
    """A room with its players joined and calibrated and its court aimed (a fifth of a test's time).
    The seeded simulation makes that state the same for the same settings, so it is built once and
    every test gets its own deep copy: exactly the state it would have built, shared with no one."""
    settings.setdefault("end_result_s", 1.0)
    key = (players, ends, balls, seed, tuple(sorted(settings.items())))
    if key not in _CALIBRATED:
        room = BocciaRoom(BocciaSettings(ends=ends, balls_per_side=balls, **settings), seed=seed, court_thread=False)
        sim = Simulation(room)
        for slot in range(players):
            sim.join(slot, name=f"P{slot}")
        throwers = Throwers(sim, dict.fromkeys(range(players)), noise_rad=0.002, seed=seed)  # no throw yet
        _CALIBRATED[key] = room, sim, throwers, throwers.calibrate(0.0)
    room, sim, throwers, t = copy.deepcopy(_CALIBRATED[key])
    throwers.aims = {slot: throw_to(plan or {}) for slot in range(players)}
    return room, sim, throwers, t


def kinds(sim, kind):
    return [e for e in sim.events if e.kind == kind]


def assert_translated(sim):
    """Every message the room sent has a sentence in every language, with the fields it needs."""
    for e in sim.events:
        if "message" in e.data:
            for lang in LANGUAGES:
                text = catalogue(lang).get(e.data["message"])
                assert text is not None, (lang, e.data["message"])
                assert all(f in e.data for f in re.findall(r"{(\w+)}", text)), (e.kind, text)


def court_codes(sim):
    return [e.data["code"] for e in kinds(sim, "boccia_court")]


def finished(room):
    """The match is over (the engine shows the results next)."""
    return lambda: room.phase in (Phase.RESULTS, Phase.FINISHED)


def test_two_ends_turns_and_points_match_the_layout():
    plan = {  # offsets from the jack (metres); distances in the comments
        ("red", 1, 1): (0.0, -0.2),  # 0.20
        ("blue", 1, 1): (0.0, 0.3),  # 0.30: blue is not closest, throws again
        ("blue", 1, 2): (0.0, 0.55),  # 0.55: still not, and out of balls
        ("red", 1, 2): (-0.22, -0.08),  # 0.23: red 2 (both closer than blue's 0.30)
        ("blue", 2, 1): (0.0, 0.2),  # end 2, blue starts: 0.20
        ("red", 2, 1): (0.0, -0.3),  # 0.30
        ("red", 2, 2): (-0.4, 0.0),  # 0.40: red is out of balls
        ("blue", 2, 2): (0.35, 0.15),  # 0.38: blue 1 (only the 0.20 beats red's 0.30)
    }
    room, sim, throwers, t = setup(ends=2, balls=2, plan=plan)
    throwers.run(t, 400.0, until=finished(room))
    assert room.phase is Phase.RESULTS
    turns = [(e.slot, e.data["side"], e.data["jack"]) for e in kinds(sim, "boccia_turn")]
    assert turns == [
        (0, "red", True),
        (0, "red", False),
        (1, "blue", False),
        (1, "blue", False),
        (0, "red", False),
        (1, "blue", True),
        (1, "blue", False),
        (0, "red", False),
        (0, "red", False),
        (1, "blue", False),
    ]
    ends = [(e.data["side"], e.data["points"]) for e in kinds(sim, "boccia_end")]
    assert ends == [("red", {"red": 2, "blue": 0}), ("blue", {"red": 0, "blue": 1})]
    assert kinds(sim, "boccia_match")[0].data == {
        "winner": "red",
        "totals": {"red": 2, "blue": 1},
        "message": "game.boccia.match_red",
    }
    result = {e.slot: e.data for e in kinds(sim, "round_result")}
    assert result[0]["side"] == "red" and result[0]["cleared"] and not result[1]["cleared"]
    # the throws as stored: distances within the navigator's few centimetres of the plan
    throws = [r for r in room.drain_results() if hasattr(r, "throw_no")]
    planned = {1: [0.2, 0.3, 0.55, math.hypot(0.22, 0.08)], 2: [0.2, 0.3, 0.4, math.hypot(0.35, 0.15)]}
    for end_no, distances in planned.items():
        got = [r.distance_m for r in throws if r.end_no == end_no]
        assert got == pytest.approx(distances, abs=0.06)
        assert [r.throw_no for r in throws if r.end_no == end_no] == [1, 2, 3, 4]
    assert {r.participant_id for r in throws if r.ball.startswith("red")} == {100}
    state = room.snapshot(room.clock)[1]
    assert state["ends_scored"] == [
        {"end": 1, "side": "red", "points": {"red": 2, "blue": 0}},
        {"end": 2, "side": "blue", "points": {"red": 0, "blue": 1}},
    ]
    assert state["winner"] == "red" and state["totals"] == {"red": 2, "blue": 1}
    json.dumps(state, allow_nan=False)
    assert not court_codes(sim).count("goal_failed")
    assert_translated(sim)


def test_snapshot_while_playing_has_the_documented_keys():
    room, sim, throwers, t = setup()
    throwers.run(t, 60.0, until=lambda: room.stage == "rolling" and not room.turn.jack)
    state = room.snapshot(room.clock)[1]
    for key in (
        "court",
        "camera",
        "court_status",
        "stage",
        "end",
        "ends",
        "balls_per_side",
        "turn",
        "jack",
        "balls",
        "sides",
        "closest",
        "last_throw",
        "ends_scored",
        "totals",
        "winner",
        "paused_reason",
        "paused_robot",
    ):
        assert key in state
    assert state["turn"] == {"side": "red", "slot": 0, "participant": "P0", "jack": False, "robot": "red1"}
    assert [b["robot"] for b in state["balls"]] == ["red1", "blue1"] and state["jack"]["thrown"]
    assert state["balls"][0]["side"] == "red" and state["balls"][0]["tracked"] and state["camera"] == "ok"
    assert state["sides"]["red"]["participants"] == ["P0"] and state["sides"]["blue"]["slots"] == [1]
    assert state["last_throw"]["robot"] == "red1" and 0 < state["last_throw"]["strength"] < 1
    json.dumps(state, allow_nan=False)


def test_one_player_plays_both_sides():
    plan = {("red", 1, 1): (0.0, -0.2), ("blue", 1, 1): (0.0, 0.4)}
    room, sim, throwers, t = setup(players=1, plan=plan)
    throwers.run(t, 200.0, until=finished(room))
    assert {e.slot for e in kinds(sim, "boccia_turn")} == {0}
    assert [e.data["side"] for e in kinds(sim, "boccia_turn")] == ["red", "red", "blue"]
    assert kinds(sim, "boccia_end")[0].data["points"] == {"red": 1, "blue": 0}
    assert [e.data["side"] for e in kinds(sim, "round_result")] == ["red"]  # one result for the one player


def test_jack_off_the_court_is_driven_back_to_the_cross():
    plan = {"jack": (2.6, -1.0), ("red", 1, 1): (0.0, -0.25), ("blue", 1, 1): (0.0, 0.35)}
    room, sim, throwers, t = setup(plan=plan)
    throwers.run(t, 200.0, until=finished(room))
    assert "ball_off_court" in court_codes(sim)
    replaced = kinds(sim, "boccia_jack_replaced")
    assert len(replaced) == 1 and math.dist(replaced[0].data["position"], room.cross) < 0.05
    assert kinds(sim, "boccia_end")[0].data["points"] == {"red": 1, "blue": 0}
    assert room.phase is Phase.RESULTS


@pytest.mark.parametrize(("fault", "stage"), [(CameraFault.FROZEN, "throw"), (CameraFault.DARK, "rolling")])
def test_camera_fault_pauses_the_game_and_it_resumes(fault, stage):
    plan = {("red", 1, 1): (0.0, -0.2), ("blue", 1, 1): (0.0, 0.4)}
    room, sim, throwers, t = setup(plan=plan)
    t = throwers.run(t, 60.0, until=lambda: room.stage == stage and room.turn and not room.turn.jack)
    room.sim.camera.fault = fault
    t = throwers.run(t, t + 3.0)
    reason = f"camera_{fault}"
    assert room.paused_reason == reason
    state = room.snapshot(room.clock)[1]
    assert state["paused_reason"] == reason and state["camera"] == str(fault)
    assert kinds(sim, "boccia_paused")[-1].data["reason"] == reason
    if stage == "rolling":  # the court stopped the rolling ball
        assert math.hypot(*room.sim.world.vel[room.sim.driver.index("red1")]) < 0.01
    else:  # swings while the camera is blind do not count
        assert room.stage == "throw" and throwers.swings[0] >= 3
    room.sim.camera.fault = CameraFault.NONE
    throwers.run(t, 200.0, until=finished(room))
    assert kinds(sim, "boccia_resumed") and "camera_recovered" in court_codes(sim)
    assert_translated(sim)
    assert kinds(sim, "boccia_end")[0].data["points"] == {"red": 1, "blue": 0}


def test_a_silent_ball_pauses_its_throw_until_it_answers_again():
    plan = {("red", 1, 1): (0.0, -0.2), ("blue", 1, 1): (0.0, 0.4)}
    room, sim, throwers, t = setup(plan=plan)
    t = throwers.run(t, 60.0, until=lambda: room.stage == "throw" and room.turn.jack)
    room.sim.driver.cut_link("red1")
    t = throwers.run(t, 60.0, until=lambda: room.stage == "throw" and not room.turn.jack and room.paused_reason)
    t = throwers.run(t, t + 3.0)
    assert room.paused_reason == "robot_unresponsive" and room.paused_robot == "red1"
    assert "robot_unresponsive" in court_codes(sim)
    assert room.snapshot(room.clock)[1]["balls"][0]["link"] == "unresponsive"
    room.sim.driver.restore_link("red1")
    throwers.run(t, 200.0, until=finished(room))
    assert "robot_recovered" in court_codes(sim) and kinds(sim, "boccia_resumed")
    assert_translated(sim)
    assert kinds(sim, "boccia_end")[0].data["points"] == {"red": 1, "blue": 0}


def test_a_ball_that_stays_silent_is_forfeited_and_the_game_goes_on():
    plan = {("red", 1, 1): (0.0, -0.2), ("blue", 1, 1): (0.0, 0.4)}
    room, sim, throwers, t = setup(plan=plan, robot_wait_s=4.0)
    t = throwers.run(t, 60.0, until=lambda: room.stage == "throw" and room.turn.jack)
    room.sim.driver.cut_link("red1")
    throwers.run(t, 200.0, until=finished(room))
    assert [e.data["robot"] for e in kinds(sim, "boccia_ball_forfeited")] == ["red1"]
    assert kinds(sim, "boccia_end")[0].data["points"] == {"red": 0, "blue": 1}
    throws = [(r.ball, r.distance_m) for r in room.drain_results() if hasattr(r, "throw_no")]
    assert throws[0] == ("red1", None) and throws[1][0] == "blue1" and throws[1][1] == pytest.approx(0.4, abs=0.06)


def test_a_silent_ball_is_replaced_by_another_of_its_side():
    plan = {("red", 1, 1): (0.0, -0.2)}
    room, sim, throwers, t = setup(balls=2, plan=plan)
    t = throwers.run(t, 60.0, until=lambda: room.stage == "throw" and room.turn.jack)
    room.sim.driver.cut_link("red1")
    throwers.run(t, 100.0, until=lambda: room.stage == "rolling" and not room.turn.jack)
    assert room.turn.robot == "red2" and room.paused_reason is None


def test_merged_balls_are_reported_and_both_keep_their_identity():
    plan = {("red", 1, 1): (0.0, -0.2), ("blue", 1, 1): (0.0, -0.2 + 0.06)}  # blue drives into red: touching
    room, sim, throwers, t = setup(plan=plan)
    throwers.run(t, 200.0, until=finished(room))
    merged = [e.data["robots"] for e in kinds(sim, "boccia_court") if e.data["code"] == "balls_merged"]
    assert ["red1", "blue1"] in [sorted(m, reverse=True) for m in merged]
    stopped = {e.data["robot"]: e.data["distance_m"] for e in kinds(sim, "boccia_ball_stopped")}
    assert stopped["red1"] == pytest.approx(0.2, abs=0.06) and stopped["blue1"] == pytest.approx(0.14, abs=0.06)
    assert kinds(sim, "boccia_end")[0].data["side"] == "blue"


@pytest.mark.parametrize(("red_y", "kick", "followed"), [(-0.95, 1.1, True), (-0.2, 2.4, False)])
def test_a_ball_knocked_off_the_court_is_dead(red_y, kick, followed):
    """A gentle knock near the edge: the tracker follows the ball over the edge. A hard one: the
    tracker loses it (it coasts where it was); the room waits for it, then counts it as out."""
    plan = {("red", 1, 1): (0.0, red_y), ("blue", 1, 1): (0.0, 0.5)}
    room, sim, throwers, t = setup(plan=plan)
    t = throwers.run(t, 100.0, until=lambda: room.stage == "throw" and room.turn.side is Side.BLUE)
    room.sim.world.push(room.sim.driver.index("red1"), (0.0, -kick))  # a foot kicks it over the top edge
    throwers.run(t, 200.0, until=finished(room))
    assert ("ball_off_court" in court_codes(sim)) is followed
    out = kinds(sim, "boccia_ball_out")
    assert [e.data["robot"] for e in out] == ["red1"] and out[0].data["seen"] is followed
    assert kinds(sim, "boccia_end")[0].data["points"] == {"red": 0, "blue": 1}  # the dead red ball scores nothing
    red = room.snapshot(room.clock)[1]["balls"][0]
    assert red["dead"] and red["distance_m"] is None
    assert_translated(sim)
    assert not red["on_court"] if followed else not red["tracked"]  # the lost ball is drawn dimmed


def test_settings_and_court_are_checked():
    with pytest.raises(GameConfigError) as err:
        BocciaSettings(ends=0).validate()
    assert err.value.code == "game.error.boccia_ends"
    with pytest.raises(GameConfigError):
        BocciaSettings(balls_per_side=7).validate()
    with pytest.raises(GameConfigError):
        make_room("boccia", 1, options={"tempo_bpm": 60})
    court, _ = simulated_court(1)
    with pytest.raises(GameConfigError) as err:
        BocciaRoom(BocciaSettings(balls_per_side=2), court=court)
    assert err.value.code == "game.error.boccia_robots"
    live = make_room("boccia", 7, options={"ends": 2, "balls_per_side": 1})
    assert live.settings.ends == 2 and sorted(live.court.robots) == sorted(ball_names(1))


def test_a_dark_camera_while_aiming_is_reported_and_aiming_is_tried_again():
    room = BocciaRoom(BocciaSettings(ends=1, balls_per_side=1), seed=3, court_thread=False)
    room.sim.camera.fault = CameraFault.DARK
    sim = Simulation(room)
    sim.join(0)
    throwers = Throwers(sim, {0: throw_to({})}, seed=3)
    t = throwers.run(throwers.calibrate(0.0), 6.0)
    assert room.court_status == "calibrating" and room.paused_reason == "court_calibrating"
    failed = kinds(sim, "boccia_court_failed")
    assert len(failed) == 1 and failed[0].data["robots"][0]["reason"] == "camera_fault"
    room.sim.camera.fault = CameraFault.NONE
    throwers.run(t, 40.0, until=lambda: room.stage == "throw")
    assert room.court_status == "ready" and room.aimed == set(ball_names(1)) and room.paused_reason is None
    assert kinds(sim, "boccia_resumed")


def test_players_have_their_sides_from_the_lobby_on():
    """The display colours a player by side on every screen: before the match starts the state
    names the sides the players in the room will get, not none (slot 0 was drawn blue, then red)."""
    room = BocciaRoom(BocciaSettings(ends=1, balls_per_side=1), seed=1, court_thread=False)
    sim = Simulation(room)
    sim.join(0, name="Hana")
    assert room.state(0.0)[1]["sides"]["red"]["slots"] == [0]
    sim.join(1, name="Kenji")
    sides = room.state(0.0)[1]["sides"]
    assert room.phase is not Phase.PLAY
    assert sides["red"]["participants"] == ["Hana"] and sides["blue"]["participants"] == ["Kenji"]
