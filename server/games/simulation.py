"""Drive a game room without a server: scripted movements or recorded streams, simulated clock.

A *script* is a list of (start second, pose) steps; it becomes a smooth angle trajectory (cosine
moves of `move_s` between held postures, Gaussian angle noise) classified frame by frame by the
real classifier (server.estimation.poses), so games see what the pipeline would give them.
`pipeline_events` runs keypoints (synthetic or a recorded stream) through the real PersonPipeline.
`Simulation` feeds a room the frames of several players in time order, the room clock being the
capture clock plus a fixed latency. `Bots` close the loop: each frame a policy looks at the room
(as a player looks at the screen) and picks the pose to move towards; `Throwers` swing a boccia
throw when it is their turn. Used by the tests, bench/games.py and `taiso boccia --sim`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from server.estimation.pipeline import PersonPipeline, PipelineConfig, PoseEvent
from server.estimation.poses import MAX_DISTANCE, POSE_NAMES, REST, REST_ANGLES, SHARPNESS, classify, pose_distances
from server.estimation.synthetic import throw_swing
from server.estimation.templates import load_template
from server.games.boccia_rules import ThrowParams
from server.games.engine import GameRoom
from server.games.room import PlayerInfo, PoseInput
from server.protocol.messages import FrameRef

FPS = 30.0
CHUNK = 6


def classify_many(angles: np.ndarray) -> list[tuple[str, float]]:
    """`poses.classify` for a batch (N, 2, 4) in one kinematics call (a test holds them equal)."""
    dist = pose_distances(np.asarray(angles, dtype=float))
    logits = -dist / SHARPNESS
    prob = np.exp(logits - logits.max(-1, keepdims=True))
    prob /= prob.sum(-1, keepdims=True)
    out = []
    for d, p in zip(dist, prob, strict=True):
        best = int(np.argmin(d))
        out.append(("unknown", float(1.0 - p.max())) if d[best] > MAX_DISTANCE else (POSE_NAMES[best], float(p[best])))
    return out


def held_angles(pose: str) -> np.ndarray:
    return REST_ANGLES if pose == REST else load_template(pose).held


def script_trajectory(
    steps: list[tuple[float, str]],
    duration_s: float,
    fps: float = FPS,
    move_s: float = 0.6,
    noise_rad: float = 0.03,
    seed: int = 0,
) -> np.ndarray:
    """Angles (T, 2, 4): rest until the first step, then each step's pose from its start second."""
    n = int(round(duration_s * fps))
    t = np.arange(n) / fps
    out = np.repeat(REST_ANGLES[None], n, axis=0).astype(float)
    current = REST_ANGLES
    for start, pose in sorted(steps):
        target = held_angles(pose)
        u = np.clip((t - start) / move_s, 0.0, 1.0)
        ease = (0.5 - 0.5 * np.cos(np.pi * u))[:, None, None]
        later = t >= start
        out[later] = (current * (1 - ease) + target * ease)[later]
        current = target
    rng = np.random.default_rng(seed)
    return out + rng.normal(0.0, noise_rad, out.shape)


def classified_events(angles: np.ndarray, fps: float = FPS, t0: float = 0.0) -> list[PoseEvent]:
    """Tracking pose events for a trajectory, classified by the real classifier."""
    events = []
    for i, a in enumerate(angles):
        pose, conf, _ = classify(a)
        events.append(PoseEvent(t0 + i / fps, "tracking", 1.0, a, None, pose, conf))
    return events


def calibration_events(seconds: float = 1.0, fps: float = FPS) -> list[PoseEvent]:
    n = int(round(seconds * fps))
    return [PoseEvent(i / fps, "calibrating", (i + 1) / (n + 1)) for i in range(n)]


def scripted_player(
    steps: list[tuple[float, str]], duration_s: float, calibrate_s: float = 1.0, seed: int = 0
) -> list[PoseEvent]:
    """A player who calibrates for `calibrate_s`, then moves per `steps` (seconds after calibration)."""
    cal = calibration_events(calibrate_s)
    angles = script_trajectory(steps, duration_s, seed=seed)
    return cal + classified_events(angles, t0=len(cal) / FPS)


def pipeline_events(
    keypoints: np.ndarray, times: list[float], config: PipelineConfig, seed: int = 0
) -> list[PoseEvent]:
    pipe = PersonPipeline(config, seed=seed)
    return [pipe.push(k, t) for k, t in zip(keypoints, times, strict=True)]


@dataclass
class Simulation:
    room: GameRoom
    latency_s: float = 0.05
    collect: bool = True  # False: leave the room's outputs to another reader (e.g. a test's `drain`)
    events: list = field(default_factory=list)
    outcomes: list = field(default_factory=list)

    def join(self, slot: int, now: float = 0.0, name: str | None = None) -> None:
        self.room.on_join(PlayerInfo(slot, 100 + slot, name or f"P{slot}"), now)
        self.drain()

    def feed(self, streams: dict[int, list[PoseEvent]], offset_s: float = 0.0) -> None:
        """Every player's events in time order (capture t + offset), each at t + offset + latency."""
        frames = sorted((ev.t + offset_s, slot, i, ev) for slot, evs in streams.items() for i, ev in enumerate(evs))
        for t, slot, i, ev in frames:
            self.room.on_pose(PoseInput(slot, FrameRef(camera="cam0", frame=i, t=t), ev), t + self.latency_s)
        self.drain()

    def until(self, now: float) -> None:
        self.room.advance(now)
        self.drain()

    def drain(self) -> None:
        if not self.collect:
            return
        events, outcomes = self.room.take()
        self.events.extend(events)
        self.outcomes.extend(outcomes)

    def kinds(self, kind: str, slot: int | None = None) -> list:
        return [e for e in self.events if e.kind == kind and (slot is None or e.slot == slot)]


Policy = Callable[[GameRoom, int, float], str]


@dataclass
class _Motion:
    angles: np.ndarray
    start: np.ndarray
    target: str = REST
    since: float = -1e9
    frame: int = 0


class Bots:
    """Simulated players: every frame each one moves (cosine, `move_s`) towards its policy's pose."""

    def __init__(
        self,
        sim: Simulation,
        policies: dict[int, Policy],
        move_s: float = 0.6,
        noise_rad: float = 0.03,
        seed: int = 0,
        fps: float = FPS,
    ):
        self.sim, self.policies, self.move_s, self.noise, self.fps = sim, policies, move_s, noise_rad, fps
        self.rng = np.random.default_rng(seed)
        self.motion = {slot: _Motion(REST_ANGLES.copy(), REST_ANGLES.copy()) for slot in policies}

    def calibrate(self, start: float, seconds: float = 1.0, slots: list[int] | None = None) -> float:
        n = int(round(seconds * self.fps))
        for i in range(n):
            t = start + i / self.fps
            for slot in slots if slots is not None else self.policies:
                self._send(slot, t, PoseEvent(t, "calibrating", (i + 1) / (n + 1)))
        self.sim.drain()
        return start + n / self.fps

    def run(self, start: float, end: float, slots: list[int] | None = None) -> float:
        """Frames from capture time `start` to `end`; returns the next frame time. Policies decide
        every CHUNK frames (0.2 s, about a human reaction step) so frames classify in batches."""
        room, n = self.sim.room, int(round((end - start) * self.fps))
        slots = slots if slots is not None else list(self.policies)
        for first in range(0, n, CHUNK):
            times = start + np.arange(first, min(n, first + CHUNK)) / self.fps
            for slot in slots:
                m = self.motion[slot]
                target = self.policies[slot](room, slot, times[0] + self.sim.latency_s)
                if target != m.target:
                    m.target, m.since, m.start = target, times[0], m.angles
            chunk = np.empty((len(slots), len(times), 2, 4))
            for k, slot in enumerate(slots):
                m = self.motion[slot]
                u = np.clip((times - m.since) / self.move_s, 0.0, 1.0)
                ease = (0.5 - 0.5 * np.cos(np.pi * u))[:, None, None]
                chunk[k] = m.start * (1 - ease) + held_angles(m.target) * ease
                m.angles = chunk[k, -1]
            noisy = chunk + self.rng.normal(0.0, self.noise, chunk.shape)
            labels = classify_many(noisy.reshape(-1, 2, 4))
            for i, t in enumerate(times):
                for k, slot in enumerate(slots):
                    pose, conf = labels[k * len(times) + i]
                    self._send(slot, float(t), PoseEvent(float(t), "tracking", 1.0, noisy[k, i], None, pose, conf))
        self.sim.drain()
        return start + n / self.fps

    def _send(self, slot: int, t: float, ev: PoseEvent) -> None:
        m = self.motion[slot]
        m.frame += 1
        self.sim.room.on_pose(PoseInput(slot, FrameRef(camera="cam0", frame=m.frame, t=t), ev), t + self.sim.latency_s)


def still(room: GameRoom, slot: int, now: float) -> str:
    return REST


Aim = Callable[[GameRoom, int], tuple[float, float, str]]  # (strength 0..1, aim radians, arm) of a throw


class Throwers:
    """Simulated boccia players: at rest until the room says it is their throw (`room.turn`, stage
    `throw`), then one swing (server.estimation.synthetic.throw_swing) of the strength and aim their
    `aim` policy picks; a swing the room did not take is simply made again."""

    def __init__(self, sim: Simulation, aims: dict[int, Aim], noise_rad: float = 0.01, seed: int = 0, fps: float = FPS):
        self.sim, self.aims, self.noise, self.fps = sim, aims, noise_rad, fps
        self.rng = np.random.default_rng(seed)
        self.queue: dict[int, list[np.ndarray]] = {slot: [] for slot in aims}
        self.frame = dict.fromkeys(aims, 0)
        self.swings = dict.fromkeys(aims, 0)

    def calibrate(self, start: float, seconds: float = 1.0) -> float:
        events = calibration_events(seconds, self.fps)
        for ev in events:
            for slot in self.aims:
                self._send(slot, start + ev.t, replace(ev, t=start + ev.t))
        self.sim.drain()
        return start + len(events) / self.fps

    def run(self, start: float, end: float, until: Callable[[], bool] | None = None) -> float:
        """Frames from `start` to `end` (or until `until()`); returns the next frame time."""
        room, t = self.sim.room, start
        while t < end and not (until and until()):
            turn = getattr(room, "turn", None) if getattr(room, "stage", None) == "throw" else None
            for slot in self.aims:
                queue = self.queue[slot]
                if not queue and turn is not None and turn.seat.slot == slot:
                    strength, aim, arm = self.aims[slot](room, slot)
                    queue.extend(throw_swing(ThrowParams().peak_for(strength), aim, arm, self.fps))
                    self.swings[slot] += 1
                angles = (queue.pop(0) if queue else REST_ANGLES) + self.rng.normal(0.0, self.noise, (2, 4))
                pose, conf = classify_many(angles[None])[0]
                self._send(slot, t, PoseEvent(t, "tracking", 1.0, angles, None, pose, conf))
            self.sim.drain()
            t += 1.0 / self.fps
        return t

    def _send(self, slot: int, t: float, ev: PoseEvent) -> None:
        self.frame[slot] += 1
        self.sim.room.on_pose(
            PoseInput(slot, FrameRef(camera="cam0", frame=self.frame[slot], t=t), ev), t + self.sim.latency_s
        )
