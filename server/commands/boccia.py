"""`taiso boccia`: a boccia match with robot balls, simulated (`--sim`) or on real hardware (`--robots`).

`--sim` plays a whole match on the simulated court (physics, IR camera, Bluetooth link) with the
real tracker and controller, either with simulated players who swing when it is their turn, or with
recorded keypoint streams (each person in them a player; the streams go through the estimation
pipeline and loop until the match ends). `--robots` drives real Sphero balls seen by a real camera
(docs/boccia.md, "Hardware"). `--synth-stream` writes a recorded stream of a player making throws.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the court pulls in OpenCV and the tracker, numpy too: imported when a match is played
    import numpy as np

    from server.games.boccia import BocciaRoom, BocciaSettings

DEFAULT_ENDS, DEFAULT_BALLS = 4, 3  # BocciaSettings' defaults (a test holds them equal)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "boccia",
        help="play a boccia match with robot balls (simulated, or real Spheros)",
        description="Play a boccia match: throws are arm swings read from the players' arm angles, "
        "robot balls roll where the throws send them, an overhead camera measures the "
        "distances to the jack. Prints the points of every end and the winner.",
        epilog="examples:\n  taiso boccia --sim --ends 2 --balls 2\n"
        "  taiso boccia --sim tests/data/streams/boccia_thrower_{a,b}.jsonl\n"
        "  taiso boccia --robots AA:..:01,AA:..:02,AA:..:03 --balls 1 --camera 0\n"
        "  taiso boccia --synth-stream throws.jsonl --throws 6 --seed 1",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument(
        "--sim", action="store_true", help="simulated court and balls; players from STREAMs, else simulated players"
    )
    mode.add_argument(
        "--robots",
        metavar="ADDR,...",
        help="real Sphero balls, by Bluetooth address: the jack, then red1.., then blue1.. "
        "(1 + 2 x --balls addresses; needs pip install 'taiso[robots]' and --camera); "
        "the players are STREAMs or simulated, in real time",
    )
    mode.add_argument(
        "--synth-stream",
        metavar="OUT",
        type=Path,
        help="write a synthetic recorded keypoint stream of one player making --throws swings",
    )
    p.add_argument(
        "streams",
        nargs="*",
        type=Path,
        metavar="STREAM",
        help="recorded keypoint streams (taiso-keypoints) whose people play, looped until the match "
        "ends; without STREAMs simulated players swing when it is their turn",
    )
    p.add_argument(
        "--camera", metavar="N|FILE", help="with --robots: the overhead IR camera, a device number or a video file"
    )
    p.add_argument(
        "--players",
        type=int,
        default=2,
        choices=range(1, 5),
        metavar="1-4",
        help="simulated players without STREAMs (default: 2; sides alternate by player)",
    )
    p.add_argument("--ends", type=int, default=DEFAULT_ENDS, help="ends in the match (default: %(default)s)")
    p.add_argument("--balls", type=int, default=DEFAULT_BALLS, help="balls per side (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulation and of the players' aim")
    p.add_argument("--throws", type=int, default=6, help="with --synth-stream: swings in the stream")
    p.add_argument("--database-url", help="store the match (a session, its players, throws and ends) here")
    p.add_argument("--max-minutes", type=float, default=30.0, help="stop after this much game time (default: 30)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from server.games.boccia import BocciaSettings
    from server.games.engine import GameConfigError

    try:
        settings = BocciaSettings(ends=args.ends, balls_per_side=args.balls).validate()
        if args.synth_stream is not None:
            return _synth_stream(args)
        court = _hardware_court(args, settings) if args.robots else None
        report = _play(args, settings, court)
    except GameConfigError as exc:
        print(f"error: {exc.code}: {exc.detail}", file=sys.stderr)
        return 2
    except HardwareError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    report.print()
    if args.database_url:
        session_id = _store(args.database_url, report, settings, args.seed)
        print(f"stored as session {session_id}")
    return 0 if report.complete else 1


class HardwareError(RuntimeError):
    """The robots or the camera cannot be used (library missing, device absent)."""


@dataclass
class Report:
    room: BocciaRoom
    names: list[str]
    results: list
    complete: bool
    seconds: float

    def print(self) -> None:
        from server.games.boccia_rules import Side

        room = self.room
        for i, end in enumerate(room.match.results):
            who = f"{end.side} wins" if end.side else "even"
            print(f"end {i + 1}: red {end.points[Side.RED]}, blue {end.points[Side.BLUE]} ({who})")
        totals = room.match.totals()
        print(f"total: red {totals[Side.RED]}, blue {totals[Side.BLUE]}")
        for side, seats in room.sides.items():
            print(f"{side}: {', '.join(s.info.name for s in seats)}")
        if not self.complete:
            print(
                f"match not finished after {self.seconds / 60:.1f} min of game time "
                f"({len(room.match.results)} of {room.settings.ends} ends)"
            )
            return
        winner = room.match.winner()
        print(f"winner: {winner}" if winner else "winner: none (a draw)")
        throws = [r for r in self.results if hasattr(r, "throw_no")]
        dead = sum(r.distance_m is None for r in throws)
        print(f"{len(throws)} throws ({dead} off the court), {self.seconds:.0f} s of game time")


def _play(args: argparse.Namespace, settings: BocciaSettings, court=None) -> Report:
    """The whole match; on a real court (`court`) paced in real time, as the balls move in it."""
    import numpy as np

    from server.games.boccia import BocciaRoom
    from server.games.engine import Phase
    from server.games.simulation import FPS, Simulation, Throwers

    room = BocciaRoom(settings, seed=args.seed, court=court, court_thread=False)
    sim = Simulation(room)
    limit = args.max_minutes * 60.0
    wait = _real_time() if court is not None else None

    def over() -> bool:
        return room.phase in (Phase.RESULTS, Phase.FINISHED)

    if args.streams:
        players = _stream_players(args.streams)
        for slot, (name, _) in enumerate(players):
            sim.join(slot, name=name)
        t = _replay_looped(sim, [events for _, events in players], limit, over, wait)
        names = [name for name, _ in players]
    else:
        rng = np.random.default_rng(args.seed)
        names = [f"Player {i + 1}" for i in range(args.players)]
        for slot, name in enumerate(names):
            sim.join(slot, name=name)
        throwers = Throwers(sim, {slot: _aiming_player(rng) for slot in range(args.players)}, seed=args.seed)
        frames = iter(range(10**9))
        t = throwers.run(
            throwers.calibrate(0.0),
            limit,
            until=over if wait is None else lambda: (wait(next(frames) / FPS), over())[1],
        )
    if court is not None:
        court.halt()
        court.driver.close()
    return Report(room, names, room.drain_results(), over(), t)


def _real_time() -> Callable[[float], None]:
    """wait(t): sleep until `t` seconds after the first call (real balls roll in real time)."""
    start: list[float] = []

    def wait(t: float) -> None:
        if not start:
            start.append(time.monotonic() - t)
        delay = start[0] + t - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    return wait


def _aiming_player(rng: np.random.Generator):
    """A simulated player: the jack somewhere down the middle, balls at the jack with some error."""

    def aim(room, slot: int) -> tuple[float, float, str]:
        turn = room.turn
        if turn.jack:
            target = (float(rng.uniform(1.4, 2.6)), 1.2 + float(rng.normal(0.0, 0.15)))
        else:
            jack = room.end.rules.layout.jack
            target = (jack[0] + float(rng.normal(0.0, 0.25)), jack[1] + float(rng.normal(0.0, 0.25)))
        robot = turn.robot or next(r for r in room.names if r.startswith(str(turn.side)) and r not in room.end.order)
        strength, angle = room.throw_towards(robot, target)
        return strength, angle, "right" if slot % 2 == 0 else "left"

    return aim


def _stream_players(paths: list[Path]) -> list[tuple[str, list]]:
    """Every person of every stream (its first camera) through the estimation pipeline."""
    import numpy as np

    from server.estimation.pipeline import PipelineConfig
    from server.games.simulation import pipeline_events
    from server.protocol.stream import StreamError, keypoint_array, read_stream

    players = []
    for path in paths:
        try:
            stream = read_stream(path)
        except (StreamError, OSError) as exc:
            raise SystemExit(f"taiso: {path}: {exc}") from exc
        cam = stream.header.cameras[0]
        frames = [f for f in stream.frames if f.camera == cam.id]
        # A person without a tracking id is known by their place in the frame (as in estimate)
        people = [(f.t, p.id if p.id is not None else i, p) for f in frames for i, p in enumerate(f.people)]
        ids = sorted({pid for _, pid, _ in people})
        if not frames or not ids:
            raise SystemExit(f"taiso: {path}: no people in the stream")
        k = cam.intrinsics  # without it the pipeline projects orthographically
        config = PipelineConfig(intrinsics=None if k is None else (k.fx, k.fy, k.cx, k.cy))
        for pid in ids:
            kept = [(t, p) for t, person_id, p in people if person_id == pid]
            kps = np.array([keypoint_array(p) for _, p in kept])
            players.append((f"{path.stem}:{pid}", pipeline_events(kps, [t for t, _ in kept], config, seed=pid)))
    return players


def _replay_looped(
    sim, streams: list[list], limit: float, over: Callable[[], bool], wait: Callable[[float], None] | None = None
) -> float:
    """Feed every player's events in time order, each stream looping (shifted by its length + 1 s)."""
    from server.games.room import PoseInput
    from server.protocol.messages import FrameRef

    periods = [ev[-1].t - ev[0].t + 1.0 for ev in streams]
    cursor, loop, frame = [0] * len(streams), [0] * len(streams), [0] * len(streams)
    t = 0.0
    while t < limit and not over():
        nxt = min(range(len(streams)), key=lambda i: streams[i][cursor[i]].t + loop[i] * periods[i])
        ev = streams[nxt][cursor[nxt]]
        t = ev.t + loop[nxt] * periods[nxt]
        frame[nxt] += 1
        if wait is not None:
            wait(t)
        shifted = type(ev)(**{**ev.__dict__, "t": t})
        sim.room.on_pose(PoseInput(nxt, FrameRef(camera="cam0", frame=frame[nxt], t=t), shifted), t + sim.latency_s)
        cursor[nxt] += 1
        if cursor[nxt] == len(streams[nxt]):
            cursor[nxt], loop[nxt] = 0, loop[nxt] + 1
        sim.drain()
    return t


def _hardware_court(args: argparse.Namespace, settings: BocciaSettings):
    """SpheroDriver + OpenCVCamera behind a RobotCourt; clear errors when either is unavailable."""
    from server.games.boccia import ball_names

    names = ball_names(settings.balls_per_side)
    addresses = [a.strip() for a in args.robots.split(",") if a.strip()]
    if len(addresses) != len(names):
        raise HardwareError(
            f"--robots needs {len(names)} addresses for {settings.balls_per_side} balls per side "
            f"({', '.join(names)}), got {len(addresses)}"
        )
    if args.camera is None:
        raise HardwareError("--robots needs --camera (a device number or a video file)")
    from server.games.robots.camera import OpenCVCamera
    from server.games.robots.court import RobotCourt

    source = int(args.camera) if args.camera.isdigit() else args.camera
    try:
        camera = OpenCVCamera(source)
    except OSError as exc:
        raise HardwareError(f"cannot open the camera {args.camera!r}: {exc}") from exc
    if camera.read() is None:
        camera.close()
        raise HardwareError(f"the camera {args.camera!r} gives no image")
    try:
        from server.games.robots.sphero import SpheroDriver

        driver = SpheroDriver(dict(zip(names, addresses, strict=True)))
    except ImportError as exc:
        camera.close()
        raise HardwareError(f"the Sphero driver needs spherov2 and bleak: pip install 'taiso[robots]' ({exc})") from exc
    except Exception as exc:  # BLE stacks raise their own types; report, do not trace
        camera.close()
        raise HardwareError(f"cannot connect to the Sphero balls: {exc}") from exc
    return RobotCourt(camera.read, driver)


def _synth_stream(args: argparse.Namespace) -> int:
    import numpy as np

    from server.estimation.synthetic import Camera, render, throwing_trajectory, to_stream
    from server.games.boccia_rules import ThrowParams
    from server.protocol.stream import write_stream

    rng = np.random.default_rng(args.seed)
    swings = [
        (float(rng.uniform(0.2, 0.8)), float(rng.uniform(-0.3, 0.3)), "right" if rng.random() < 0.7 else "left")
        for _ in range(max(1, args.throws))
    ]
    angles = throwing_trajectory([(ThrowParams().peak_for(s), a, arm) for s, a, arm in swings], gap_s=1.5)
    cameras = [Camera()]
    person = render(angles, cameras, noise_px=1.5, seed=args.seed)
    meta = {
        "generator": "taiso boccia --synth-stream",
        "seed": args.seed,
        "tpose_seconds": 2.0,
        "swings": [{"strength": round(s, 3), "aim_rad": round(a, 3), "arm": arm} for s, a, arm in swings],
    }
    header, frames = to_stream([person], cameras, 30.0, meta)
    write_stream(args.synth_stream, header, frames)
    print(f"wrote {len(frames)} frame lines ({len(swings)} throws) to {args.synth_stream}")
    return 0


def _store(url: str, report: Report, settings: BocciaSettings, seed: int) -> int:
    """The match as a session of its own: centre "taiso boccia --sim", new participants, its rows."""
    import hashlib
    import secrets
    from datetime import timedelta

    from sqlalchemy import select

    from server.db.engine import make_engine, migrate, session_factory
    from server.db.models import Centre, GameSession, Participant, SessionPlayer, utcnow
    from server.db.results import BocciaEndOutcome, BocciaThrowOutcome, record_result
    from server.games.boccia import BocciaThrowResult

    migrate(url)
    with session_factory(make_engine(url))() as db:
        centre = db.scalar(select(Centre).where(Centre.name == "taiso boccia --sim"))
        if centre is None:
            centre = Centre(name="taiso boccia --sim")
            db.add(centre)
            db.flush()
        start = utcnow()
        game = GameSession(
            centre_id=centre.id,
            game="boccia",
            seed=seed,
            status="ended",
            options={"ends": settings.ends, "balls_per_side": settings.balls_per_side},
            display_token_hash=hashlib.sha256(secrets.token_bytes(16)).hexdigest(),
            ended_at=start + timedelta(seconds=report.seconds),
        )
        db.add(game)
        ids = {}
        for slot, seat in sorted(report.room.seats.items()):
            person = Participant(centre_id=centre.id, display_name=seat.info.name)
            db.add(person)
            db.flush()
            ids[seat.info.participant_id] = person.id
            game.players.append(
                SessionPlayer(
                    slot=slot,
                    participant_id=person.id,
                    join_code=f"{secrets.randbelow(10**6):06d}",
                    join_code_expires_at=start,
                )
            )
        db.commit()
        for r in report.results:
            at = start + timedelta(seconds=r.at)
            if isinstance(r, BocciaThrowResult):
                record_result(
                    db,
                    BocciaThrowOutcome(game.id, ids[r.participant_id], r.end_no, r.throw_no, r.ball, r.distance_m, at),
                )
            else:
                winner = None if r.winner_participant_id is None else ids[r.winner_participant_id]
                record_result(db, BocciaEndOutcome(game.id, r.end_no, winner, r.points, at, winner_side=r.winner_side))
        return game.id
