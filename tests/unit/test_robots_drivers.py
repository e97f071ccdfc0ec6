"""The driver interface and its simulator implementation (link faults, motion timeout)."""

import math

import numpy as np
import pytest

from server.games.robots.driver import LinkState
from server.games.robots.sim_driver import SimulatedCourt, SimulatedDriver
from server.games.robots.world import CourtWorld, PhysicsParams


def world(n: int = 2) -> CourtWorld:
    w = CourtWorld(n, physics=PhysicsParams(heading_drift=0.0, speed_gain_spread=0.0))
    w.heading_offset[:] = 0.0
    w.scatter(min_gap=0.3, edge_gap=0.3)
    return w


def test_roll_moves_the_named_ball_in_its_own_frame():
    w = world()
    drv = SimulatedDriver(w, names=["red", "blue"])
    start = w.pos.copy()
    assert drv.roll("blue", 0.4, math.pi / 2)
    w.step(1.5)
    assert np.allclose(w.pos[0], start[0])
    assert w.pos[1, 1] - start[1, 1] > 0.3 and abs(w.pos[1, 0] - start[1, 0]) < 0.1


def test_bad_commands_are_refused_clearly():
    drv = SimulatedDriver(world())
    with pytest.raises(KeyError, match="unknown robot"):
        drv.roll("nobody", 0.2, 0.0)
    with pytest.raises(ValueError, match="speed"):
        drv.roll("ball0", -0.2, 0.0)
    with pytest.raises(ValueError, match="one name per ball"):
        SimulatedDriver(world(), names=["only-one"])


def test_a_ball_that_stops_answering_is_reported_once_and_its_recovery_too():
    w = world()
    drv = SimulatedDriver(w)
    drv.cut_link("ball0")
    assert not drv.roll("ball0", 0.5, 0.0)
    assert not drv.ping("ball0")
    assert drv.link("ball0") == LinkState.UNRESPONSIVE
    assert [e.code for e in drv.drain_events()] == ["robot_unresponsive"]
    assert w.cmd_speed[0] == 0.0  # the command never arrived
    drv.restore_link("ball0")
    assert drv.ping("ball0") and drv.link("ball0") == LinkState.CONNECTED
    assert [e.code for e in drv.drain_events()] == ["robot_recovered"]


def test_a_silent_ball_keeps_rolling_until_its_motion_timeout():
    court = SimulatedCourt(world(1))
    court.driver.roll("ball0", 0.3, 0.0)
    court.driver.cut_link("ball0")
    for _ in range(30):
        court.step()
    assert np.linalg.norm(court.world.vel[0]) > 0.2  # still going on the last command
    for _ in range(60):
        court.step()
    assert np.allclose(court.world.vel[0], 0.0)


def test_dead_battery_lets_the_ball_roll_out_freely():
    w = world(1)
    drv = SimulatedDriver(w)
    drv.roll("ball0", 0.8, 0.0)
    w.step(1.0)
    drv.cut_link("ball0", battery_dead=True)
    assert not w.powered[0]
    assert not drv.stop("ball0")
