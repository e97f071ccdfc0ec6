"""The ball physics the simulated driver and camera share."""

import numpy as np

from server.games.robots.world import CourtGeometry, CourtWorld, Occluder, PhysicsParams


def still_world(n: int = 1, **physics) -> CourtWorld:
    w = CourtWorld(n, physics=PhysicsParams(heading_drift=0.0, speed_gain_spread=0.0, **physics))
    w.heading_offset[:] = 0.0
    return w


def test_geometry_maps_the_view_to_640x480():
    g = CourtGeometry()
    assert g.image_size == (640, 480)
    assert abs(g.ball_radius_px - 7.3) < 1e-9
    assert g.on_court(np.array([[1.6, 1.2], [0.05, 1.2]])).tolist() == [True, False]


def test_roll_follows_heading_plus_offset_at_commanded_speed():
    w = still_world()
    w.heading_offset[0] = np.pi / 2  # the robot's 0 points down the image
    w.place(0, (1.6, 0.5))
    w.command(0, 0.5, 0.0)
    w.step(1.0)  # turn + accelerate
    start = w.pos[0].copy()
    w.step(1.0)
    moved = w.pos[0] - start
    assert abs(np.linalg.norm(moved) - 0.5) < 0.03
    assert abs(moved[0]) < 0.02 and moved[1] > 0


def test_stop_brakes_within_a_few_centimetres_and_free_rolling_goes_further():
    braked, free = still_world(), still_world()
    for w in (braked, free):
        w.place(0, (0.5, 1.2))
        w.command(0, 1.0, 0.0)
        w.step(2.0)
        w.command(0, 0.0, 0.0)
    free.powered[0] = False  # battery dead: no active braking
    x_b, x_f = braked.pos[0, 0], free.pos[0, 0]
    braked.step(2.0)
    free.step(2.0)
    assert np.allclose(braked.vel, 0.0) and braked.pos[0, 0] - x_b < 0.3
    assert free.pos[0, 0] - x_f > braked.pos[0, 0] - x_b + 0.5


def test_head_on_collision_passes_momentum_on():
    w = still_world(2)
    w.place(0, (1.0, 1.2))
    w.place(1, (1.3, 1.2))
    w.powered[:] = False  # two free balls
    w.vel[0] = (1.0, 0.0)
    w.step(0.5)
    assert w.vel[1, 0] > 0.6 and w.vel[0, 0] < 0.3
    assert np.linalg.norm(w.pos[1] - w.pos[0]) >= 2 * w.geometry.ball_radius_m - 1e-6


def test_deadband_and_heading_drift():
    w = CourtWorld(1, physics=PhysicsParams(heading_drift=0.05))
    w.place(0, (1.6, 1.2))
    before = w.heading_offset.copy()
    w.command(0, 0.01, 0.0)  # below the deadband
    w.step(2.0)
    assert np.allclose(w.pos[0], (1.6, 1.2))
    assert not np.allclose(w.heading_offset, before)


def test_leg_occludes_a_share_of_the_ball():
    w = still_world(2)
    w.place(0, (1.0, 1.0))
    w.place(1, (2.0, 1.0))
    w.occluders.append(Occluder(center=np.array([1.0, 1.0])))
    frac = w.occluded_fraction()
    assert frac[0] == 1.0 and frac[1] == 0.0
