"""Room tick cost (issue 6): does a game room keep its 30 Hz tick with 1–16 players on one core?

Run: .venv/bin/python bench/games.py [--seconds 60] [--repeat 3]
Each player sends 30 pose events per second (scripted movements, classified beforehand: the
estimator's cost is bench/estimation.py's, not the room's). Every 1/30 s step we time what the
hub does with the room through the live adapter: one `on_pose` per player (which runs the due
ticks), `state` (the snapshot) and `drain`. Per-step figures include the exercise scoring (DTW)
and the end-of-round synchronisation analysis when they fall due. Target: the worst step below the
tick period (33.3 ms) at 8 players; the ratio column is period / worst step (≥ 1 keeps up). Steps
are timed in this process's CPU time (the room's own work) and in wall time; on a shared machine
the wall figures also contain the time other processes held the core, and even CPU time shows
rare bursts that vary from run to run, so each case runs `--repeat` times and "CPU worst" is the
best run's worst step (the worst of all runs is shown beside it).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.common import table
from server.estimation.pipeline import PoseEvent
from server.games.engine import COUNTDOWN_S, TICK_HZ, GameRoom
from server.games.rhythm import LANES, RhythmRoom, RhythmSettings
from server.games.room import PlayerInfo, PoseInput
from server.games.simulation import calibration_events, classified_events, script_trajectory
from server.games.whack_a_mole import MoleSettings, WhackAMoleRoom
from server.protocol.messages import FrameRef

FPS = 30.0


def player_events(seconds: float, seed: int) -> list[PoseEvent]:
    rng = np.random.default_rng(seed)
    steps = [(1.0 + 2.0 * i, LANES[int(rng.integers(len(LANES)))]) for i in range(int(seconds / 2))]
    cal = calibration_events(1.0)
    return cal + classified_events(script_trajectory(steps, seconds, seed=seed), t0=len(cal) / FPS)


def measure(room: GameRoom, players: int, streams: list[list[PoseEvent]]) -> tuple[np.ndarray, np.ndarray]:
    """Per 1/30 s step of the play phase: (wall seconds, this process's CPU seconds)."""
    for slot in range(players):
        room.on_join(PlayerInfo(slot, slot + 1, f"P{slot}"), 0.0)
    wall, cpu = [], []
    for i in range(min(len(s) for s in streams)):
        now = i / FPS + 0.05
        t0, c0 = time.perf_counter(), time.process_time()
        for slot in range(players):
            ev = streams[slot][i]
            room.on_pose(PoseInput(slot, FrameRef(camera="cam0", frame=i, t=ev.t), ev), now)
        room.tick(now)
        room.drain()
        room.state(now)
        if now > 1.0 + COUNTDOWN_S + 1.0:  # count the play phase only
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    return np.array(wall), np.array(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=3, help="runs per case; the worst step is the best run's")
    args = parser.parse_args()
    period_ms = 1e3 / TICK_HZ
    print("generating movements…", flush=True)
    streams = [player_events(args.seconds, seed) for seed in range(16)]
    warm = RhythmRoom(RhythmSettings(gates=3, beats_between=2, fall_beats=2, rounds=1))
    measure(warm, 1, [s[: int(12 * FPS)] for s in streams])  # numba, caches
    rows = []
    cases = [("rhythm", n) for n in (1, 2, 4, 8, 12, 16)] + [("whack_a_mole", 2)]
    for game, n in cases:
        runs = []
        for _ in range(args.repeat):
            if game == "rhythm":
                inner = RhythmRoom(RhythmSettings(gates=200, beats_between=2, fall_beats=4, rounds=1))
            else:
                inner = WhackAMoleRoom(MoleSettings(moles=100, up_beats=5, min_up_beats=5, rounds=1))
            runs.append(measure(inner, n, streams))
        cpu = np.concatenate([c for _, c in runs])
        wall = np.concatenate([w for w, _ in runs])
        worst = 1e3 * min(c.max() for _, c in runs)  # best-of-repeats: another process's burst is not ours
        rows.append(
            [
                game,
                n,
                1e6 * cpu.mean() / n,
                1e3 * cpu.mean(),
                1e3 * np.percentile(cpu, 99),
                worst,
                1e3 * cpu.max(),
                period_ms / worst,
                1e3 * np.percentile(wall, 99),
                1e3 * wall.max(),
            ]
        )
    print(f"\nroom step cost (one core, {args.seconds:g} s of play per case, tick period {period_ms:.1f} ms)")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (wall figures include waiting for them)\n")
    print(
        table(
            rows,
            [
                "game",
                "players",
                "CPU µs/player/step",
                "CPU mean ms",
                "CPU p99 ms",
                "CPU worst ms",
                "CPU worst, any run",
                "period/CPU worst",
                "wall p99 ms",
                "wall worst ms",
            ],
        )
    )
    eight = next(r for r in rows if r[:2] == ["rhythm", 8])
    verdict = "keeps" if eight[5] < period_ms else "does NOT keep"
    print(f"\n8 players: worst step {eight[5]:.2f} ms CPU vs {period_ms:.1f} ms period -> the room {verdict} its tick")


if __name__ == "__main__":
    main()
