"""Aiming and closed-loop driving on the simulated court (camera -> tracker -> fuzzy -> driver)."""

import math

import numpy as np

from server.games.robots.aiming import aim
from server.games.robots.navigation import BallNavigator, drive_to
from server.games.robots.sim_driver import SimulatedCourt
from server.games.robots.tracker import BallTracker
from server.games.robots.world import CourtWorld


def ready_court(seed: int) -> tuple[SimulatedCourt, BallTracker]:
    w = CourtWorld(3, seed=seed)
    w.scatter(min_gap=0.3, edge_gap=0.35)
    court = SimulatedCourt(w)
    tracker = BallTracker(seed=seed)
    for _ in range(10):
        tracker.update(court.step())
    return court, tracker


def test_aiming_finds_the_robots_ball_and_its_heading_offset():
    court, tracker = ready_court(seed=21)
    result = aim("ball1", court.step, tracker, court.driver)
    assert result.ok
    ball = court.world.geometry.to_px(court.world.pos[1])
    track = next(t for t in tracker.tracks() if t.id == result.track_id)
    assert np.hypot(track.x - ball[0], track.y - ball[1]) < 2.0
    error = math.remainder(result.heading_offset - court.world.heading_offset[1], 2 * math.pi)
    assert abs(math.degrees(error)) < 5.0


def test_aiming_a_silent_robot_reports_it():
    court, tracker = ready_court(seed=22)
    court.driver.cut_link("ball0")
    assert aim("ball0", court.step, tracker, court.driver).reason == "robot_unresponsive"


def test_fuzzy_loop_stops_the_ball_within_5_cm_of_the_target():
    court, tracker = ready_court(seed=23)
    result = aim("ball0", court.step, tracker, court.driver)
    w = court.world
    target = np.array([1.6, 1.2]) if np.linalg.norm(w.pos[0] - (1.6, 1.2)) > 0.4 else np.array([0.8, 0.8])
    w.heading_offset[0] += math.radians(15)  # the gyro drifted since aiming
    r = drive_to(
        court.step,
        tracker,
        court.driver,
        "ball0",
        result.track_id,
        BallNavigator(result.heading_offset),
        w.geometry.to_px(target),
    )
    assert r.reached and r.reason == "arrived"
    assert np.linalg.norm(w.pos[0] - target) < 0.05
    assert np.allclose(w.vel[0], 0.0, atol=0.01)


def test_drive_gives_up_when_the_ball_stops_answering():
    court, tracker = ready_court(seed=24)
    ball = court.world.geometry.to_px(court.world.pos[2])
    track = min(tracker.tracks(), key=lambda t: np.hypot(t.x - ball[0], t.y - ball[1]))
    court.driver.cut_link("ball2")
    r = drive_to(court.step, tracker, court.driver, "ball2", track.id, BallNavigator(0.0), np.array([320.0, 240.0]))
    assert not r.reached and r.reason == "robot_unresponsive"
