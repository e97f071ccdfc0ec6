"""The boccia court as the game room sees it: balls by robot name, goals, status and events.

`RobotCourt` ties a frame source, the tracker and a robot driver together and advances everything
in `tick()` (one camera frame), so a room can call it from its own loop. It binds each robot to its
track by aiming (`calibrate`), drives balls to goals with the fuzzy controller, and turns every
failure it can see into an event with a code (for translation) and an English message:

- camera_frozen / camera_dark / camera_recovered: all balls are stopped while the camera is blind;
  their goals resume when it sees again;
- robot_unresponsive / robot_recovered: from the driver's acknowledgements (idle balls are pinged);
  a silent ball's goal is dropped;
- ball_lost / ball_found: a robot's ball vanished from view (knocked away, covered) / re-found near
  where it was last seen, or as the only new ball while it is the only one missing (put back by
  hand), which restores its identity (otherwise `calibrate([robot])` again);
- ball_off_court / ball_on_court: a ball crossed the court's edge;
- balls_merged / balls_separated: two balls touch and form one blob; both keep their identity;
- ball_arrived / goal_failed: a goal was reached (ball stopped within `arrive_m`) / given up.
Positions are in metres in the court frame of `CourtGeometry` (image-aligned, y down).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from server.games.robots.aiming import AimingParams, AimResult, aim
from server.games.robots.camera import CameraFault, Frame, FrameHealth
from server.games.robots.driver import LinkState, RobotDriver
from server.games.robots.navigation import BallNavigator, NavigatorParams
from server.games.robots.tracker import BallTracker, Track, TrackerParams, TrackEvent
from server.games.robots.world import CourtGeometry


@dataclass(frozen=True)
class CourtEvent:
    code: str
    subjects: tuple[str, ...]  # robot names (or track ids as "track:N" for unbound balls)
    message: str


@dataclass(frozen=True)
class BallState:
    robot: str | None
    track_id: int | None
    position: tuple[float, float] | None  # metres; None when not in view
    velocity: tuple[float, float]
    seen: bool
    on_court: bool
    link: LinkState | None
    goal: tuple[float, float] | None


@dataclass(frozen=True)
class CourtSnapshot:
    timestamp: float
    camera: str  # ok | frozen | dark
    balls: list[BallState]
    events: list[CourtEvent]


@dataclass
class _Robot:
    name: str
    track_id: int | None = None  # None: not calibrated, or its ball is out of sight
    navigator: BallNavigator | None = None  # None: not calibrated
    goal: np.ndarray | None = None  # pixels
    goal_started: float = 0.0
    last_px: np.ndarray | None = None
    off_court: bool = False


@dataclass
class RobotCourt:
    next_frame: Callable[[], Frame | None]
    driver: RobotDriver
    geometry: CourtGeometry = field(default_factory=CourtGeometry)
    navigator_params: NavigatorParams | None = None
    goal_timeout_s: float = 20.0
    control_every: int = 2
    ping_every_s: float = 1.0
    refind_px: float = 40.0

    def __post_init__(self) -> None:
        params = TrackerParams(radius_px=self.geometry.ball_radius_px)
        self.tracker = BallTracker(self.geometry.image_size, params)
        self.health = FrameHealth()
        self.robots = {name: _Robot(name) for name in self.driver.robots}
        self.camera_fault: CameraFault | None = None
        self._tick = 0
        self._last_ping = -np.inf
        self._tracks: dict[int, Track] = {}
        self._time = 0.0
        self._nav = self.navigator_params or NavigatorParams(px_per_m=self.geometry.px_per_m)

    # --- set-up -----------------------------------------------------------------------------
    def calibrate(self, robots: list[str] | None = None, params: AimingParams | None = None) -> list[AimResult]:
        """Aim each robot in turn (balls must be at rest and apart); binds robot -> track."""
        results = []
        for name in robots or list(self.robots):
            result = aim(name, self._checked_frame, self.tracker, self.driver, params)
            if result.ok:
                assert result.heading_offset is not None, "a successful aim has its heading"
                robot = self.robots[name]
                robot.track_id = result.track_id
                robot.navigator = BallNavigator(result.heading_offset, self._nav)
            results.append(result)
        return results

    # --- commands ---------------------------------------------------------------------------
    def send_to(self, robot: str, target_m: tuple[float, float], max_speed: float | None = None) -> None:
        """Drive `robot`'s ball to a court point (a throw: `RollCommand.target`, `.speed`);
        progress shows up in the snapshots (`ball_arrived`, `goal_failed`)."""
        r = self._robot(robot)
        if r.navigator is None:
            raise ValueError(f"robot {robot!r} is not calibrated")
        if not np.all(np.isfinite(target_m)) or len(target_m) != 2:
            raise ValueError("target must be two finite coordinates in metres")
        params = self._nav if max_speed is None else replace(self._nav, max_speed=max_speed)
        r.goal = self.geometry.to_px(np.asarray(target_m, float))
        r.goal_started = self._time
        r.navigator = BallNavigator(r.navigator.heading_offset, params)

    def halt(self, robot: str | None = None) -> None:
        """Stop one ball (or all) and forget its goal."""
        for r in [self._robot(robot)] if robot else list(self.robots.values()):
            r.goal = None
            self.driver.stop(r.name)

    # --- the loop ---------------------------------------------------------------------------
    def tick(self) -> CourtSnapshot:
        frame = self.next_frame()
        events: list[CourtEvent] = []
        fault = self.health.check(frame)
        if fault != self.camera_fault:
            events.append(self._camera_event(fault))
            if fault is not None:
                for r in self.robots.values():
                    if r.goal is not None:
                        self.driver.stop(r.name)
            self.camera_fault = fault
        if fault is None and frame is not None:
            self._time = frame.timestamp
            out = self.tracker.update(frame)
            self._tracks = {t.id: t for t in out.tracks}
            self._track_events(out.events, events)
            self._bindings(events)
            self._control(events)
        self._links(events)
        self._tick += 1
        return CourtSnapshot(self._time, str(fault) if fault else "ok", self._states(), events)

    # --- internals --------------------------------------------------------------------------
    def _robot(self, name: str) -> _Robot:
        if name not in self.robots:
            raise KeyError(f"unknown robot {name!r}")
        return self.robots[name]

    def _checked_frame(self) -> Frame:
        frame = self.next_frame()
        if frame is None or self.health.check(frame) is not None:
            raise RuntimeError("camera fault during calibration")
        return frame

    def _camera_event(self, fault: CameraFault | None) -> CourtEvent:
        if fault == CameraFault.FROZEN:
            return CourtEvent("camera_frozen", (), "The court camera froze; balls stopped.")
        if fault == CameraFault.DARK:
            return CourtEvent("camera_dark", (), "The court camera sees nothing; balls stopped.")
        return CourtEvent("camera_recovered", (), "The court camera works again.")

    def _name(self, track_id: int) -> str:
        for r in self.robots.values():
            if r.track_id == track_id:
                return r.name
        return f"track:{track_id}"

    def _track_events(self, tracker_events: list[TrackEvent], events: list[CourtEvent]) -> None:
        for e in tracker_events:
            names = tuple(self._name(i) for i in e.ids)
            if e.kind == "merged":
                events.append(CourtEvent("balls_merged", names, f"Balls {' and '.join(names)} touch."))
            elif e.kind == "separated":
                events.append(CourtEvent("balls_separated", names, f"Balls {' and '.join(names)} are apart again."))

    def _refind(self, r: _Robot, bound: set[int], lost: int) -> int | None:
        """A free track near where the ball vanished, or the only free one if only it is lost."""
        free = [t for i, t in self._tracks.items() if i not in bound]
        if not free:
            return None
        if r.last_px is not None:
            d = [np.hypot(t.x - r.last_px[0], t.y - r.last_px[1]) for t in free]
            k = int(np.argmin(d))
            if d[k] < self.refind_px:
                return free[k].id
        return free[0].id if lost == 1 and len(free) == 1 else None

    def _bindings(self, events: list[CourtEvent]) -> None:
        bound = {r.track_id for r in self.robots.values() if r.track_id is not None}
        lost = sum(1 for r in self.robots.values() if r.navigator is not None and r.track_id not in self._tracks)
        for r in self.robots.values():
            if r.navigator is None:
                continue
            track = self._tracks.get(r.track_id) if r.track_id is not None else None
            if track is None:
                if r.track_id is not None:  # just lost: remember where, wait for a re-find
                    events.append(CourtEvent("ball_lost", (r.name,), f"Ball {r.name} is out of sight."))
                    r.track_id = None
                    if r.goal is not None:
                        self.driver.stop(r.name)
                found = self._refind(r, bound, lost)
                if found is not None:
                    r.track_id = found
                    bound.add(found)
                    events.append(CourtEvent("ball_found", (r.name,), f"Ball {r.name} is back in sight."))
                continue
            r.last_px = np.array([track.x, track.y])
            off = not bool(self.geometry.on_court(self.geometry.to_m(r.last_px))[0])
            if off != r.off_court:
                r.off_court = off
                code, text = ("ball_off_court", "left the court") if off else ("ball_on_court", "is back on the court")
                events.append(CourtEvent(code, (r.name,), f"Ball {r.name} {text}."))

    def _control(self, events: list[CourtEvent]) -> None:
        if self._tick % self.control_every:
            return
        for r in self.robots.values():
            if r.goal is None or r.navigator is None:
                continue
            track = self._tracks.get(r.track_id) if r.track_id is not None else None
            if track is None:
                continue  # lost: wait (stopped) for a re-find or the timeout
            if self._time - r.goal_started > self.goal_timeout_s:
                self.halt(r.name)
                events.append(CourtEvent("goal_failed", (r.name,), f"Ball {r.name} did not reach its goal in time."))
                continue
            cmd = r.navigator.step(np.array([track.x, track.y]), np.array([track.vx, track.vy]), r.goal)
            if cmd.arrived:
                self.driver.stop(r.name)
                r.goal = None
                events.append(CourtEvent("ball_arrived", (r.name,), f"Ball {r.name} reached its goal."))
            else:
                self.driver.roll(r.name, cmd.speed, cmd.heading)

    def _links(self, events: list[CourtEvent]) -> None:
        if self._time - self._last_ping >= self.ping_every_s:
            self._last_ping = self._time
            for r in self.robots.values():
                if r.goal is None:
                    self.driver.ping(r.name)
        for e in self.driver.drain_events():
            events.append(CourtEvent(e.code, (e.robot,), e.message))
            if e.code == "robot_unresponsive":
                self.robots[e.robot].goal = None

    def _states(self) -> list[BallState]:
        out = []
        bound: set[int] = set()
        for r in self.robots.values():
            track = self._tracks.get(r.track_id) if r.track_id is not None else None
            if track is not None:
                bound.add(track.id)
            out.append(self._state(r.name, track, self.driver.link(r.name), r.goal))
        out += [self._state(None, t, None, None) for i, t in self._tracks.items() if i not in bound]
        return out

    def _state(
        self, robot: str | None, track: Track | None, link: LinkState | None, goal_px: np.ndarray | None
    ) -> BallState:
        g = self.geometry
        goal = tuple(g.to_m(goal_px)) if goal_px is not None else None
        if track is None:
            return BallState(robot, None, None, (0.0, 0.0), False, False, link, goal)
        pos = g.to_m(np.array([track.x, track.y]))
        vel = g.to_m(np.array([track.vx, track.vy]))
        return BallState(
            robot,
            track.id,
            (float(pos[0]), float(pos[1])),
            (float(vel[0]), float(vel[1])),
            track.seen,
            bool(g.on_court(pos)[0]),
            link,
            goal,
        )
