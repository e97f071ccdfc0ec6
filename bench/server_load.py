"""Load benchmark of the community server: N simulated phones sending keypoints at 30 messages/s
each to a live `taiso serve` on loopback, one display connected.

Measures the end-to-end latency from a capture message leaving a phone to the first display
snapshot that reflects it (p50, p99; a snapshot reflects the newest frame estimated per player),
messages the server dropped (newest-only policy), server CPU (psutil, whole process), and whether
the lag grows over the run (first vs last third: an unbounded queue would make it grow).

Target (issue 5): p99 <= 50 ms at 16 phones on this 2-core machine. The phones and the display
run in this process and share the two cores with the server. Each (estimation processes, snapshot
rate) pair gets its own server; one thread at 30 Hz, the earlier default, is the baseline.

Shared virtual machines pause: an idle process here sees the whole VM stop for 20-265 ms several
times a minute, and every frame in flight then waits as long. A probe process (real-time priority
when allowed, so the benchmark's own load does not delay it) sleeps 1 ms at a time and records
every gap over 20 ms. The table reports those pauses, and a second p99 over the frames whose
journey overlapped no pause: the server's own tail. Both figures are printed; neither replaces
the other.

    .venv/bin/python bench/server_load.py [--phones 8 16 32] [--seconds 10] [--processes 0 2]
        [--snapshot-hz 30 60] [--repeat N] [--aligned]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
import psutil
import websockets

from server.commands import admin
from server.estimation import synthetic
from server.estimation.templates import load_template

TARGET_P99_MS = 50.0
RATE_HZ = 30.0
PASSWORD = "benchmark password"
PAUSE_S = 0.020  # a 1 ms sleeper that wakes this late was not scheduled: the machine paused
ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bootstrap(url: str) -> None:
    os.environ["DATABASE_URL"] = url
    os.environ["TAISO_BENCH_PASSWORD"] = PASSWORD
    admin.create_centre(argparse.Namespace(name="Bench Centre"))
    admin.create_user(
        argparse.Namespace(
            centre="Bench Centre",
            username="bench",
            display_name=None,
            role="admin",
            password_env="TAISO_BENCH_PASSWORD",
        )
    )


def start_server(url: str, port: int, processes: int, snapshot_hz: float) -> subprocess.Popen:
    env = {
        **os.environ,
        "DATABASE_URL": url,
        "TAISO_ESTIMATION_PROCESSES": str(processes),
        "TAISO_SNAPSHOT_HZ": str(snapshot_hz),
    }
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "taiso"), "serve", "--port", str(port), "--log-level", "warning"], env=env
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            httpx.get(f"http://127.0.0.1:{port}/healthz")
            return proc
        except httpx.TransportError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("server did not start")


def phone_frames(seconds: float, seed: int) -> list[list]:
    """Keypoints for one phone: T-pose lead-in, then pose1 repeated (17x3 lists per frame)."""
    tpl = load_template("pose1").angles
    reps = int(np.ceil(seconds * RATE_HZ / len(tpl))) + 1
    angles = np.concatenate([synthetic.tpose_lead_in(tpl[0]), np.tile(tpl, (reps, 1, 1))])
    kps = synthetic.render(angles[: int(seconds * RATE_HZ)], noise_px=1.0, seed=seed).keypoints[0]
    return [[[None if not np.isfinite(v) else round(float(v), 2) for v in kp] for kp in frame] for frame in kps]


async def phone(url: str, code: str, frames: list, sent: dict, stats: dict, start: float) -> None:
    async with websockets.connect(url) as ws:
        await ws.send(
            json.dumps({"type": "join", "v": 1, "code": code, "camera": {"id": "cam0", "width": 1204, "height": 1204}})
        )
        welcome = json.loads(await ws.recv())
        assert welcome["type"] == "welcome", welcome

        accounted = {"n": 0}

        async def read() -> None:
            async for raw in ws:
                msg = json.loads(raw)
                if msg["type"] == "ack":
                    stats["acked"] += 1
                    stats["dropped"] += len(msg["dropped"])
                    accounted["n"] += 1 + len(msg["dropped"])

        reader = asyncio.create_task(read())
        for i, kp in enumerate(frames):
            delay = start + i / RATE_HZ - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
            payload = json.dumps(
                {
                    "type": "keypoints",
                    "v": 1,
                    "camera": "cam0",
                    "frame": i,
                    "t": i / RATE_HZ,
                    "people": [{"keypoints": kp}],
                }
            )
            sent[i] = time.perf_counter()
            await ws.send(payload)
            stats["sent"] += 1
        deadline = time.perf_counter() + 5.0  # let the last acks arrive
        while accounted["n"] < len(frames) and time.perf_counter() < deadline:
            await asyncio.sleep(0.05)
        reader.cancel()


async def display(url: str, session: dict, sent: list[dict], latencies: list, stop: asyncio.Event) -> None:
    async with websockets.connect(url, max_size=2**24) as ws:
        await ws.send(
            json.dumps({"type": "subscribe", "v": 1, "session": session["id"], "token": session["display_token"]})
        )
        seen = [-1] * len(sent)
        while not stop.is_set():
            try:
                raw = await asyncio.wait_for(ws.recv(), 0.5)
            except TimeoutError:
                continue
            now = time.perf_counter()
            msg = json.loads(raw)
            if msg["type"] != "snapshot":
                continue
            for p in msg["players"]:
                ref = p["last_frame"]
                if ref and ref["frame"] > seen[p["slot"]] and ref["frame"] in sent[p["slot"]]:
                    seen[p["slot"]] = ref["frame"]
                    sent_at = sent[p["slot"]][ref["frame"]]
                    latencies.append((now - sent_at, sent_at))


def pause_probe(conn: mp.connection.Connection) -> None:
    """Record (start, end) of every gap over PAUSE_S in a 1 ms sleep loop until told to stop."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        realtime = True
    except (AttributeError, PermissionError, OSError):
        realtime = False
    pauses, last = [], time.perf_counter()
    while not conn.poll():
        time.sleep(0.001)
        now = time.perf_counter()
        if now - last > PAUSE_S:
            pauses.append((last, now))
        last = now
    conn.send((realtime, pauses))


def start_pause_probe() -> tuple[mp.Process, mp.connection.Connection]:
    ours, theirs = mp.get_context("spawn").Pipe()
    probe = mp.get_context("spawn").Process(target=pause_probe, args=(theirs,), daemon=True)
    probe.start()
    return probe, ours


def stop_pause_probe(probe: mp.Process, conn: mp.connection.Connection) -> tuple[bool, list]:
    conn.send("stop")
    realtime, pauses = conn.recv()
    probe.join(timeout=5)
    return realtime, pauses


def untouched(latencies: np.ndarray, sent_at: np.ndarray, pauses: list) -> np.ndarray:
    """Mask of the frames whose send-to-display interval overlaps none of the machine's pauses."""
    received = sent_at + latencies
    ok = np.ones(len(latencies), dtype=bool)
    for start, end in pauses:
        ok &= (received < start) | (sent_at > end)
    return ok


def _steal() -> float:
    """CPU seconds the hypervisor took from this virtual machine (0 where not reported)."""
    return float(getattr(psutil.cpu_times(), "steal", 0.0))


def _cpu(procs: list[psutil.Process]) -> float:
    """CPU seconds of the server and its worker processes."""
    total = 0.0
    for p in procs[:1] + procs[0].children(recursive=True):
        times = p.cpu_times()
        total += times.user + times.system
    return total


async def run_level(
    base: str, token: str, n: int, seconds: float, procs: list[psutil.Process], aligned: bool = False
) -> dict:
    api = httpx.AsyncClient(base_url=base, headers={"Authorization": f"Bearer {token}"})
    people = [(await api.post("/api/participants", json={"display_name": f"P{n}-{i}"})).json() for i in range(n)]
    session = (
        await api.post("/api/sessions", json={"template": "pose1", "participants": [p["id"] for p in people]})
    ).json()
    ws_base = base.replace("http", "ws")
    frames = [phone_frames(seconds, seed=i) for i in range(n)]
    sent: list[dict] = [{} for _ in range(n)]
    stats = {"sent": 0, "acked": 0, "dropped": 0}
    latencies: list = []
    stop = asyncio.Event()
    viewer = asyncio.create_task(display(ws_base + "/ws/display", session, sent, latencies, stop))
    probe, probe_conn = start_pause_probe()
    await asyncio.sleep(0.5)
    me = psutil.Process()
    cpu0, mine0, wall0 = _cpu(procs), sum(me.cpu_times()[:2]), time.perf_counter()
    steal0 = _steal()
    start = time.perf_counter() + 0.5
    # Real phones' cameras tick independently: each phone starts at its own phase of the frame
    # period (spread evenly). --aligned sends every phone's frame at the same instant (worst case).
    phase = [0.0 if aligned else i / (n * RATE_HZ) for i in range(n)]
    await asyncio.gather(
        *(
            phone(
                ws_base + "/ws/capture", session["players"][i]["join_code"], frames[i], sent[i], stats, start + phase[i]
            )
            for i in range(n)
        )
    )
    cpu1, mine1, wall1 = _cpu(procs), sum(me.cpu_times()[:2]), time.perf_counter()
    steal = (_steal() - steal0) / (wall1 - wall0) / (os.cpu_count() or 1)
    stop.set()
    await viewer
    realtime, pauses = stop_pause_probe(probe, probe_conn)
    await api.post(f"/api/sessions/{session['id']}/end")
    await api.aclose()
    lat = np.array([x[0] for x in latencies]) * 1000
    at = np.array([x[1] for x in latencies])
    clean = lat[untouched(lat / 1000, at, pauses)]
    pauses = [(a, b) for a, b in pauses if a >= start]
    # Lag growth over the tracking part only (the T-pose calibration of the first 2 s is cheap).
    tracking = lat[np.argsort(at)][np.sort(at) >= start + 2.0]
    thirds = np.array_split(tracking, 3) if len(tracking) >= 3 else [tracking] * 3
    cpu = (cpu1 - cpu0) / (wall1 - wall0)
    return {
        "phones": n,
        "sent": stats["sent"],
        "acked": stats["acked"],
        "dropped": stats["dropped"],
        "reflected": len(lat),
        "p50": float(np.percentile(lat, 50)) if len(lat) else float("nan"),
        "p99": float(np.percentile(lat, 99)) if len(lat) else float("nan"),
        "p99_clean": float(np.percentile(clean, 99)) if len(clean) else float("nan"),
        "clean_share": len(clean) / max(len(lat), 1),
        "pauses": len(pauses),
        "paused_ms": 1000 * sum(b - a for a, b in pauses),
        "longest_pause_ms": 1000 * max((b - a for a, b in pauses), default=0.0),
        "probe_realtime": realtime,
        "first_third_p50": float(np.median(thirds[0])) if len(lat) else float("nan"),
        "last_third_p50": float(np.median(thirds[-1])) if len(lat) else float("nan"),
        "cpu": cpu * 100,
        "client_cpu": 100 * (mine1 - mine0) / (wall1 - wall0),
        "steal": steal * 100,
    }


def estimator_capacity() -> float:
    """Frames per second one core estimates with the server's real-time pipeline (tracking)."""
    from server.realtime.estimation_link import realtime_pipeline

    frames = phone_frames(8.0, seed=99)
    camera = synthetic.Camera().info().model_copy(update={"intrinsics": None})
    pipeline = realtime_pipeline("pose1", 0, camera)
    costs = []
    for i, kp in enumerate(frames):
        start = time.perf_counter()
        event = pipeline.push(np.array(kp, dtype=float), i / RATE_HZ)
        if event.status == "tracking" and i > 70:  # compiled and past the calibration
            costs.append(time.perf_counter() - start)
    return 1.0 / float(np.median(costs))


def pause_text(r: dict) -> str:
    return f"{r['pauses']}/{r['paused_ms']:.0f}/{r['longest_pause_ms']:.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--phones", type=int, nargs="+", default=[8, 16, 32])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument(
        "--processes",
        type=int,
        nargs="+",
        default=[0, 2],
        help="TAISO_ESTIMATION_PROCESSES values to compare (0 = one thread)",
    )
    parser.add_argument(
        "--snapshot-hz", type=float, nargs="+", default=[30.0, 60.0], help="TAISO_SNAPSHOT_HZ values to compare"
    )
    parser.add_argument(
        "--aligned",
        action="store_true",
        help="all phones send at the same instant (worst case) instead of at spread phases",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="run every configuration this many times, round robin (shared machines are noisy)",
    )
    args = parser.parse_args()
    rows = []
    capacity = estimator_capacity()
    configs = [(p, hz) for p in args.processes for hz in args.snapshot_hz]
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{tmp}/bench.db"
        bootstrap(url)
        for processes, hz in configs * args.repeat:
            port = free_port()
            server = start_server(url, port, processes, hz)
            base = f"http://127.0.0.1:{port}"
            try:
                token = httpx.post(base + "/api/auth/token", data={"username": "bench", "password": PASSWORD}).json()[
                    "access_token"
                ]
                procs = [psutil.Process(server.pid)]
                for n in args.phones:
                    row = asyncio.run(run_level(base, token, n, args.seconds, procs, args.aligned))
                    rows.append({"processes": processes, "hz": hz, **row})
            finally:
                server.terminate()
                server.wait(timeout=30)
    print(
        f"\nserver load: {args.seconds:.0f} s per level, {RATE_HZ:.0f} messages/s per phone "
        f"({'all at the same instant' if args.aligned else 'phases spread over the frame period'}), "
        f"one display, loopback, {os.cpu_count()} cores (clients share them)"
    )
    print(
        f"{'procs':>5} {'snap Hz':>7} {'phones':>6} {'sent':>6} {'acked':>6} {'dropped':>7} {'drop %':>6} "
        f"{'p50 ms':>7} {'p99 ms':>7} {'p99/target':>10} {'lag 1st/3rd ms':>15} {'server CPU %':>12} "
        f"{'client CPU %':>12} {'steal %':>7} {'pauses n/ms/max':>16} {'p99 unpaused':>12} {'unpaused %':>10}"
    )
    for r in rows:
        print(
            f"{r['processes']:>5} {r['hz']:>7.0f} {r['phones']:>6} {r['sent']:>6} {r['acked']:>6} "
            f"{r['dropped']:>7} {100 * r['dropped'] / max(r['sent'], 1):>6.1f} {r['p50']:>7.1f} {r['p99']:>7.1f} "
            f"{r['p99'] / TARGET_P99_MS:>10.2f} "
            f"{r['first_third_p50']:>6.1f}/{r['last_third_p50']:<8.1f} {r['cpu']:>12.0f} {r['client_cpu']:>12.0f} "
            f"{r['steal']:>7.1f} {pause_text(r):>16} {r['p99_clean']:>12.1f} {100 * r['clean_share']:>10.1f}"
        )
    if args.repeat > 1:
        print(f"median over {args.repeat} runs:")
        for processes, hz in configs:
            for n in args.phones:
                same = [r for r in rows if (r["processes"], r["hz"], r["phones"]) == (processes, hz, n)]
                p99 = float(np.median([r["p99"] for r in same]))
                p50 = float(np.median([r["p50"] for r in same]))
                clean = float(np.median([r["p99_clean"] for r in same]))
                print(
                    f"  procs {processes}, {hz:.0f} Hz, {n} phones: p50 {p50:.1f} ms, "
                    f"p99 {p99:.1f} ms ({p99 / TARGET_P99_MS:.2f} of the target), "
                    f"p99 of unpaused frames {clean:.1f} ms ({clean / TARGET_P99_MS:.2f}), "
                    f"dropped {np.median([100 * r['dropped'] / max(r['sent'], 1) for r in same]):.1f} %"
                )
    print(
        f"target: p99 <= {TARGET_P99_MS:.0f} ms at 16 phones (ratio <= 1.00); 'lag' compares "
        "the median latency of the first and last third of the run after calibration "
        "(growth = a queue)."
    )
    print(
        f"estimator capacity measured here first: {capacity:.0f} tracked frames/s per core "
        f"(16 phones need {16 * RATE_HZ:.0f}/s, 32 need {32 * RATE_HZ:.0f}/s)"
    )
    print(
        "procs 0 at 30 Hz = one estimation thread, the previous default (baseline); server CPU "
        f"includes its worker processes; steal = CPU time the hypervisor took from this VM. Load "
        f"average during the run: {os.getloadavg()[0]:.2f}"
    )
    realtime = all(r["probe_realtime"] for r in rows)
    print(
        f"pauses: gaps over {1000 * PAUSE_S:.0f} ms in a 1 ms sleep loop "
        f"({'real-time priority' if realtime else 'normal priority: our own load can delay it too'}); "
        "'p99 unpaused' leaves out the frames in flight during one."
    )


if __name__ == "__main__":
    main()
