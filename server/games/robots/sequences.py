"""Simulated IR sequences with ground truth, for the tracking benchmark (Fig. 5.13) and tests.

Balls are driven with random roll commands (new speed and heading every 1-3 s, steered back when
they near the court's edge), so they accelerate, brake, touch and collide; a leg walks across the
court and stands over a ball now and then.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from server.games.robots.camera import Frame, SimulatedIRCamera
from server.games.robots.world import CourtWorld, Occluder


@dataclass(frozen=True)
class TruthFrame:
    frame: Frame
    positions_px: np.ndarray  # (n, 2)
    visible: np.ndarray  # (n,) in view and less than half hidden


def simulated_sequence(
    n_balls: int, n_frames: int, seed: int = 0, fps: float = 30.0, max_speed: float = 0.8, legs: bool = True
) -> Iterator[TruthFrame]:
    """Yield rendered frames with the true ball centres in pixels."""
    world = CourtWorld(n_balls, seed=seed)
    world.scatter()
    camera = SimulatedIRCamera(world, seed=seed + 1000)
    rng = np.random.default_rng(seed + 2000)
    next_change = np.zeros(n_balls)
    geo = world.geometry
    x0, y0, x1, y1 = geo.court_bounds
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    leg = Occluder(center=np.array([-1.0, -1.0]), half_axes=(0.11, 0.06))
    leg_velocity = np.zeros(2)
    dt = 1 / fps
    for _ in range(n_frames):
        for i in np.nonzero(world.time >= next_change)[0]:
            speed = rng.uniform(0.0, max_speed) if rng.random() < 0.75 else 0.0
            heading = rng.uniform(-np.pi, np.pi)
            world.command(int(i), speed, heading - world.heading_offset[i])
            next_change[i] = world.time + rng.uniform(1.0, 3.0)
        near_edge = ~geo.on_court(world.pos) | (
            np.minimum(world.pos - (x0, y0), (x1, y1) - world.pos).min(axis=1) < 0.3
        )
        for i in np.nonzero(near_edge)[0]:
            back = np.arctan2(*(centre - world.pos[i])[::-1])
            world.command(int(i), 0.4, back - world.heading_offset[i])
        if legs:
            leg_velocity = _walk_leg(world, leg, leg_velocity, rng, dt)
        yield TruthFrame(
            camera.read(), geo.to_px(world.pos), geo.in_view(world.pos) & (world.occluded_fraction() < 0.5)
        )
        world.step(dt)


def _walk_leg(
    world: CourtWorld, leg: Occluder, velocity: np.ndarray, rng: np.random.Generator, dt: float
) -> np.ndarray:
    """A leg steps onto a random ball, stands there a while, then leaves the view."""
    if not world.occluders:
        if rng.random() < 0.01:
            target = world.pos[rng.integers(world.n_balls)]
            leg.center = target + rng.normal(0, 0.02, 2)
            leg.angle = rng.uniform(0, np.pi)
            world.occluders.append(leg)
            return rng.normal(0, 0.3, 2)
        return velocity
    leg.center = leg.center + velocity * dt
    if rng.random() < 0.03:  # lifts the foot off the court
        world.occluders.clear()
    return velocity * 0.9
