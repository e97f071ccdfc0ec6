"""The court facade the room calls: goals, status and an event for each kind of bad input."""

import numpy as np
import pytest

from server.games.robots.camera import CameraFault
from server.games.robots.court import RobotCourt
from server.games.robots.sim_driver import SimulatedCourt
from server.games.robots.world import CourtWorld


@pytest.fixture(scope="module")
def calibrated():
    """A court with two calibrated robots (aiming is the slow part: done once per module)."""
    w = CourtWorld(2, seed=31)
    w.place(0, (1.0, 1.2))
    w.place(1, (2.2, 1.2))
    sim = SimulatedCourt(w)
    court = RobotCourt(sim.step, sim.driver)
    for _ in range(10):
        court.tick()
    results = court.calibrate()
    assert all(r.ok for r in results), results
    return sim, court


def ticks(court: RobotCourt, n: int, until: str | None = None) -> list[str]:
    """Event codes of up to `n` ticks (stopping early once `until` was seen)."""
    codes: list[str] = []
    for _ in range(n):
        codes += [e.code for e in court.tick().events]
        if until in codes:
            break
    return codes


def test_snapshot_names_balls_by_robot_in_metres(calibrated):
    sim, court = calibrated
    snap = court.tick()
    assert snap.camera == "ok"
    by_robot = {b.robot: b for b in snap.balls}
    for i, name in enumerate(["ball0", "ball1"]):
        assert np.linalg.norm(np.array(by_robot[name].position) - sim.world.pos[i]) < 0.01
        assert by_robot[name].on_court and by_robot[name].link == "connected"


def test_send_to_reaches_the_goal_and_says_so(calibrated):
    sim, court = calibrated
    court.send_to("ball0", (1.3, 0.9))
    codes = ticks(court, 300, until="ball_arrived")
    assert "ball_arrived" in codes
    assert np.linalg.norm(sim.world.pos[0] - (1.3, 0.9)) < 0.05


def test_camera_freeze_stops_the_balls_and_recovery_resumes(calibrated):
    sim, court = calibrated
    court.send_to("ball1", (2.0, 0.6))
    ticks(court, 6)
    sim.camera.fault = CameraFault.FROZEN
    codes = ticks(court, 30)
    assert "camera_frozen" in codes and court.tick().camera == "frozen"
    assert np.linalg.norm(sim.world.vel[1]) < 0.01  # stopped while blind
    sim.camera.fault = CameraFault.NONE
    codes = ticks(court, 300, until="ball_arrived")
    assert "camera_recovered" in codes and "ball_arrived" in codes
    assert np.linalg.norm(sim.world.pos[1] - (2.0, 0.6)) < 0.05


def test_dark_camera_is_reported(calibrated):
    sim, court = calibrated
    sim.camera.fault = CameraFault.DARK
    codes = ticks(court, 3)
    sim.camera.fault = CameraFault.NONE
    codes += ticks(court, 3)
    assert codes.count("camera_dark") == 1 and codes.count("camera_recovered") == 1


def test_a_ball_knocked_off_the_court_is_reported_and_found_again(calibrated):
    sim, court = calibrated
    w = sim.world
    start = w.pos[0].copy()
    w.vel[0] = (-1.5, 0.0)  # kicked towards the left edge (x0 = 0.1 m)
    w.powered[0] = False
    codes = ticks(court, 40, until="ball_off_court")
    assert "ball_off_court" in codes
    state = next(b for b in court.tick().balls if b.robot == "ball0")
    assert state.position is None or not state.on_court
    w.powered[0] = True
    codes = ticks(court, 30)  # it rolls out of view
    assert "ball_lost" in codes
    w.place(0, tuple(start))  # a helper puts it back
    codes = ticks(court, 30, until="ball_found")
    assert "ball_found" in codes
    state = next(b for b in court.tick().balls if b.robot == "ball0")
    assert np.linalg.norm(np.array(state.position) - start) < 0.01 and state.on_court


def test_touching_balls_are_reported_merged_and_keep_their_names(calibrated):
    sim, court = calibrated
    w = sim.world
    r = w.geometry.ball_radius_m
    contact = w.pos[0] + (2 * r + 0.002, 0.0)
    codes: list[str] = []
    # ball1 is rolled by hand, slowing down, until it touches ball0: at most 3 cm a frame (0.9 m/s;
    # where the calibration left the balls depends on the machine's floating point, and a fixed
    # share of a long way was a 5 m/s throw that no tracker follows)
    for _ in range(120):
        step = 0.15 * (contact - w.pos[1])
        w.place(1, tuple(w.pos[1] + step * min(1.0, 0.03 / max(np.linalg.norm(step), 1e-9))))
        codes += [e.code for e in court.tick().events]
    w.place(1, tuple(contact))
    codes += ticks(court, 10)
    assert "balls_merged" in codes
    snap = court.tick()
    by_robot = {b.robot: b for b in snap.balls}
    for i, name in enumerate(["ball0", "ball1"]):
        assert by_robot[name].position is not None
        assert np.linalg.norm(np.array(by_robot[name].position) - w.pos[i]) < 0.02


def test_a_ball_that_stops_answering_loses_its_goal_and_is_reported(calibrated):
    sim, court = calibrated
    court.send_to("ball1", (2.5, 1.8))
    ticks(court, 4)
    sim.driver.cut_link("ball1")
    codes = ticks(court, 10)
    assert codes.count("robot_unresponsive") == 1
    state = next(b for b in court.tick().balls if b.robot == "ball1")
    assert state.goal is None and state.link == "unresponsive"
    sim.driver.restore_link("ball1")
    assert "robot_recovered" in ticks(court, 40)


def test_unknown_or_uncalibrated_robots_and_bad_targets_are_refused(calibrated):
    _, court = calibrated
    with pytest.raises(KeyError):
        court.send_to("nobody", (1.0, 1.0))
    with pytest.raises(ValueError, match="finite"):
        court.send_to("ball0", (float("nan"), 1.0))
    sim = SimulatedCourt(CourtWorld(1))
    with pytest.raises(ValueError, match="not calibrated"):
        RobotCourt(sim.step, sim.driver).send_to("ball0", (1.0, 1.0))
