"""Physics of Sphero balls on a boccia court, so control and tracking can be tested closed-loop.

One `CourtWorld` is shared by the simulated driver (which sets each robot's roll command) and the
simulated IR camera (which renders it). Units are metres, seconds and radians; the world frame is
aligned with the camera image (x to the right, y down), angles are `atan2(dy, dx)` in that frame.

A Sphero is self-propelled: it steers its internal heading towards the commanded one and its speed
towards the commanded speed, brakes actively when told to stop, and only rolls freely (rolling
friction) when its battery is dead; each ball's speed gain differs a little (battery, wear) and
very slow commands do not overcome static friction. Its internal heading frame is rotated by an
unknown offset against the court (what aiming calibrates) that drifts (gyro drift). Balls collide
elastically with restitution; the court has no walls, so a ball can leave it (and the view).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

SPHERO_RADIUS_M = 0.0365  # Sphero SPRK+: 73 mm diameter


@dataclass(frozen=True)
class CourtGeometry:
    """Camera field of view and the court rectangle inside it (metres), plus the pixel scale."""

    view_m: tuple[float, float] = (3.2, 2.4)
    px_per_m: float = 200.0  # 3.2 m x 2.4 m -> 640 x 480
    court_margin_m: float = 0.1
    ball_radius_m: float = SPHERO_RADIUS_M

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return round(self.view_m[0] * self.px_per_m), round(self.view_m[1] * self.px_per_m)

    @property
    def ball_radius_px(self) -> float:
        return self.ball_radius_m * self.px_per_m

    @property
    def court_bounds(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the playing area in metres."""
        m = self.court_margin_m
        return m, m, self.view_m[0] - m, self.view_m[1] - m

    def to_px(self, xy_m: np.ndarray) -> np.ndarray:
        return np.asarray(xy_m, dtype=float) * self.px_per_m

    def to_m(self, xy_px: np.ndarray) -> np.ndarray:
        return np.asarray(xy_px, dtype=float) / self.px_per_m

    def on_court(self, xy_m: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = self.court_bounds
        p = np.atleast_2d(xy_m)
        return (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)

    def in_view(self, xy_m: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(xy_m)
        r = self.ball_radius_m
        return (p[:, 0] >= -r) & (p[:, 0] <= self.view_m[0] + r) & (p[:, 1] >= -r) & (p[:, 1] <= self.view_m[1] + r)


@dataclass
class Occluder:
    """A person's leg seen from above: an ellipse (metres) of skin/cloth, dimmer than tape in IR."""

    center: np.ndarray
    half_axes: tuple[float, float] = (0.07, 0.05)
    angle: float = 0.0
    intensity: float = 95.0

    def covers(self, xy: np.ndarray) -> np.ndarray:
        d = np.atleast_2d(xy) - np.asarray(self.center, dtype=float)
        c, s = np.cos(self.angle), np.sin(self.angle)
        u = (d[:, 0] * c + d[:, 1] * s) / self.half_axes[0]
        v = (-d[:, 0] * s + d[:, 1] * c) / self.half_axes[1]
        return u * u + v * v <= 1.0


@dataclass
class PhysicsParams:
    """Dynamics constants of a Sphero SPRK+ on a hard floor (rounded, plausible values)."""

    max_speed: float = 2.0  # m/s, the thesis's speed range [0, 2]
    speed_tau: float = 0.25  # s, first-order speed response
    max_accel: float = 2.5  # m/s^2 when driving
    brake_decel: float = 3.0  # m/s^2 when commanded to stop
    rolling_decel: float = 0.4  # m/s^2 free rolling (link lost, motors off)
    turn_rate: float = 6.0  # rad/s the internal heading can turn
    heading_drift: float = 0.03  # rad/sqrt(s) random walk of the heading offset
    speed_gain_spread: float = 0.15  # per-ball speed gain in 1 +- spread (battery, wear)
    deadband: float = 0.03  # m/s: slower commands do not overcome static friction
    restitution: float = 0.8
    substep: float = 1 / 240


@dataclass
class CourtWorld:
    """State of every ball; `step(dt)` advances it. Indices are robot indices."""

    n_balls: int
    geometry: CourtGeometry = field(default_factory=CourtGeometry)
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    seed: int = 0
    time: float = 0.0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        n = self.n_balls
        self.pos = np.zeros((n, 2))
        self.vel = np.zeros((n, 2))
        self.heading = np.zeros(n)  # direction the drive points (world frame)
        self.heading_offset = self.rng.uniform(-np.pi, np.pi, n)  # world = robot + offset
        spread = self.physics.speed_gain_spread
        self.speed_gain = self.rng.uniform(1 - spread, 1 + spread, n)
        self.cmd_speed = np.zeros(n)
        self.cmd_heading = np.zeros(n)  # in the robot's own frame
        self.powered = np.ones(n, dtype=bool)  # False: link lost, motors off
        self.occluders: list[Occluder] = []

    def place(self, index: int, xy: tuple[float, float]) -> None:
        self.pos[index] = xy
        self.vel[index] = 0.0

    def scatter(self, min_gap: float = 0.05, edge_gap: float = 0.0) -> None:
        """Place all balls at random non-overlapping spots, `edge_gap` inside the court's edge."""
        x0, y0, x1, y1 = self.geometry.court_bounds
        m = 2 * self.geometry.ball_radius_m + edge_gap
        placed: list[np.ndarray] = []
        while len(placed) < self.n_balls:
            p = self.rng.uniform((x0 + m, y0 + m), (x1 - m, y1 - m))
            if all(np.linalg.norm(p - q) > 2 * self.geometry.ball_radius_m + min_gap for q in placed):
                placed.append(p)
        self.pos[:] = placed
        self.vel[:] = 0.0

    def command(self, index: int, speed: float, robot_heading: float) -> None:
        """What a Sphero does with `roll(speed, heading)`: its own frame, speed clipped."""
        self.cmd_speed[index] = float(np.clip(speed, 0.0, self.physics.max_speed))
        self.cmd_heading[index] = robot_heading

    def push(self, index: int, velocity: tuple[float, float]) -> None:
        """An external knock (a foot, a cane): adds velocity to the ball."""
        self.vel[index] += velocity

    def step(self, dt: float) -> None:
        n_sub = max(1, round(dt / self.physics.substep))
        h = dt / n_sub
        ph = self.physics
        drift = self.rng.normal(0.0, ph.heading_drift * np.sqrt(h), (n_sub, self.n_balls))
        _integrate(
            self.pos, self.vel, self.heading, self.heading_offset, drift,
            self.cmd_heading, self.cmd_speed * self.speed_gain, self.powered & (self.cmd_speed > ph.deadband),
            self.powered, h, ph.turn_rate, ph.speed_tau, ph.max_accel, ph.brake_decel, ph.rolling_decel,
            2 * self.geometry.ball_radius_m, ph.restitution,
        )  # fmt: skip
        self.time += dt

    def occluded_fraction(self) -> np.ndarray:
        """Share of each ball's disc hidden by an occluder (ground truth for the benchmark)."""
        if not self.occluders:
            return np.zeros(self.n_balls)
        r = self.geometry.ball_radius_m
        ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
        rad = np.sqrt(np.linspace(0.05, 1, 4))
        offs = (rad[:, None, None] * r * np.stack([np.cos(ang), np.sin(ang)], -1)).reshape(-1, 2)
        pts = self.pos[:, None, :] + offs[None]
        hidden = np.zeros(pts.shape[:2], dtype=bool)
        for occ in self.occluders:
            hidden |= occ.covers(pts.reshape(-1, 2)).reshape(pts.shape[:2])
        return hidden.mean(axis=1)


@numba.njit(cache=True, nogil=True)
def _integrate(
    pos, vel, heading, offset, drift, cmd_heading, desired_speed, driving, powered,
    h, turn_rate, speed_tau, max_accel, brake_decel, rolling_decel, contact, restitution,
):  # fmt: skip
    """`len(drift)` substeps of `h` seconds: heading, drive or brake, then collisions. Compiled:
    numpy spent tens of calls per substep on arrays of a few balls (most of a simulated frame)."""
    n = pos.shape[0]
    for s in range(drift.shape[0]):
        for i in range(n):
            offset[i] += drift[s, i]
            d = cmd_heading[i] + offset[i] - heading[i]
            turn = np.arctan2(np.sin(d), np.cos(d))
            heading[i] += min(max(turn, -turn_rate * h), turn_rate * h)
            speed = np.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2)
            if driving[i]:
                ax = (np.cos(heading[i]) * desired_speed[i] - vel[i, 0]) / speed_tau
                ay = (np.sin(heading[i]) * desired_speed[i] - vel[i, 1]) / speed_tau
                a_norm = np.sqrt(ax * ax + ay * ay)
                if a_norm > max_accel:
                    ax, ay = ax * max_accel / a_norm, ay * max_accel / a_norm
                vel[i, 0] += ax * h
                vel[i, 1] += ay * h
            else:  # braking (powered) or rolling freely (motors off)
                decel = brake_decel if powered[i] else rolling_decel
                if speed <= decel * h:
                    vel[i, 0] = vel[i, 1] = 0.0
                else:
                    vel[i, 0] -= vel[i, 0] / speed * decel * h
                    vel[i, 1] -= vel[i, 1] / speed * decel * h
            pos[i, 0] += vel[i, 0] * h
            pos[i, 1] += vel[i, 1] * h
        _collide(pos, vel, contact, restitution)


@numba.njit(cache=True, nogil=True)
def _collide(pos, vel, contact, restitution):
    """Touching pairs (found before any is moved) exchange the approaching normal velocity
    (equal masses, restitution) and are pushed apart to touching."""
    n = pos.shape[0]
    before = pos.copy()
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy = before[i, 0] - before[j, 0], before[i, 1] - before[j, 1]
            dist = np.sqrt(dx * dx + dy * dy)
            if dist >= contact:
                continue
            dij = max(dist, 1e-9)
            nx, ny = dx / dij, dy / dij
            rel = (vel[i, 0] - vel[j, 0]) * nx + (vel[i, 1] - vel[j, 1]) * ny
            if rel < 0:  # approaching
                impulse = -(1 + restitution) / 2 * rel
                vel[i, 0] += impulse * nx
                vel[i, 1] += impulse * ny
                vel[j, 0] -= impulse * nx
                vel[j, 1] -= impulse * ny
            push = (contact - dij) / 2
            pos[i, 0] += nx * push
            pos[i, 1] += ny * push
            pos[j, 0] -= nx * push
            pos[j, 1] -= ny * push
