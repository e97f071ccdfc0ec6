"""A legit phone's round trip while /ws/* is attacked (issue 17): idle, then 20 clients sending
30 MB messages before joining, then one joined client flooding pings; p99 ratio to idle.

One `taiso serve` (default settings, SQLite in a temporary directory) on loopback; the legit
phone runs in this process and sends keypoints at 30 Hz and a `ping` every 100 ms, and its
ping → pong and keypoints → ack times are measured in every phase; the attackers run in a
child process (so that their work does not starve this process's measurements of the GIL), on
bare sockets (30 MB messages and bursts of pings, pre-masked with a zero key).
Target: p99 under attack within 2x of idle.

    .venv/bin/python bench/ws_abuse.py [--seconds 8] [--repeat 1]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import socket
import struct
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from server_load import PASSWORD, bootstrap, free_port, phone_frames, start_server

TARGET_RATIO = 2.0
BIG_CLIENTS = 20
BIG_BYTES = 30_000_000
CAMERA = {"id": "front", "width": 1280, "height": 720}


# ---- attackers (child process) ---------------------------------------------------------------
def _upgrade(port: int) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    sock.sendall(
        f"GET /ws/capture HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
        "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        "Sec-WebSocket-Version: 13\r\n\r\n".encode()
    )
    reply = b""
    while b"\r\n\r\n" not in reply:
        chunk = sock.recv(4096)
        if not chunk:
            raise OSError("closed during the upgrade")
        reply += chunk
    if not reply.startswith(b"HTTP/1.1 101"):
        raise OSError(reply.split(b"\r\n")[0].decode())
    return sock


def _big_sender(port: int, stop: threading.Event, counts: dict) -> None:
    """Before joining: one 30 MB text message after another, each on a new socket."""
    frame = bytes([0x81, 0x80 | 127]) + struct.pack(">Q", BIG_BYTES) + b"\x00" * 4
    payload = memoryview(b" " * BIG_BYTES)  # masked with a zero key: sent as is
    while not stop.is_set():
        try:
            with _upgrade(port) as sock:
                counts["sockets"] += 1
                sock.sendall(frame)
                sock.sendall(payload)
                counts["sent_whole"] += 1
        except OSError:  # refused at the door, or cut off by the server (the expected end)
            counts["refused"] += 1
            time.sleep(0.01)


def _masked_text(text: str) -> bytes:
    """A client text frame masked with a zero key (the payload goes as is)."""
    data = text.encode()
    size = bytes([0x80 | len(data)]) if len(data) < 126 else bytes([0x80 | 126]) + struct.pack(">H", len(data))
    return bytes([0x81]) + size + b"\x00" * 4 + data


def _pinger(port: int, code: str, stop: threading.Event, counts: dict) -> None:
    """A joined phone sending pings as fast as the socket takes them (thousands of frames per
    write, as a determined client would); it joins again, resuming its place, when closed."""
    burst = _masked_text(json.dumps({"type": "ping", "v": 1})) * 5000
    token = None
    while not stop.is_set():
        try:
            with _upgrade(port) as sock:
                join = {"type": "join", "v": 1, "code": code, "camera": {**CAMERA, "id": "flood"}}
                if token:
                    join["resume_token"] = token
                sock.sendall(_masked_text(json.dumps(join)))
                reply = sock.recv(65536)
                if b'"welcome"' in reply:
                    counts["joins"] += 1
                    token = json.loads(reply[reply.index(b"{") :])["resume_token"]
                while not stop.is_set():
                    sock.sendall(burst)
                    counts["pings"] += 5000
        except (OSError, ValueError):
            counts["closed"] += 1
            time.sleep(0.01)


def attack(kind: str, port: int, code: str, seconds: float, out: mp.Queue) -> None:
    stop = threading.Event()
    counts = {"sockets": 0, "sent_whole": 0, "refused": 0, "joins": 0, "pings": 0, "closed": 0}
    if kind == "big":
        threads = [
            threading.Thread(target=_big_sender, args=(port, stop, counts), daemon=True) for _ in range(BIG_CLIENTS)
        ]
    else:
        threads = [threading.Thread(target=_pinger, args=(port, code, stop, counts), daemon=True)]
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join(timeout=15)
    out.put(counts)


# ---- the legit phone (this process) ----------------------------------------------------------
async def legit_phone(url: str, code: str, seconds: float, frames: list) -> dict[str, list[float]]:
    import websockets

    rtt: dict[str, list[float]] = {"ping": [], "ack": []}
    sent: dict[str, float] = {}
    async with websockets.connect(url, max_size=2**24) as ws:
        await ws.send(json.dumps({"type": "join", "v": 1, "code": code, "camera": CAMERA}))
        assert json.loads(await ws.recv())["type"] == "welcome"

        async def read() -> None:
            async for raw in ws:
                msg = json.loads(raw)
                if msg["type"] in ("pong", "ack") and (t0 := sent.pop(msg.get("ref") or "", None)):
                    rtt["ping" if msg["type"] == "pong" else "ack"].append(time.perf_counter() - t0)

        reader = asyncio.create_task(read())
        start = time.perf_counter()
        i = 0
        while (now := time.perf_counter()) - start < seconds:
            line = frames[i % len(frames)]
            ref = f"k{i}"
            sent[ref] = now
            await ws.send(
                json.dumps(
                    {
                        "type": "keypoints",
                        "v": 1,
                        "id": ref,
                        "camera": "front",
                        "t": i / 30.0,
                        "frame": i,
                        "people": line,
                    }
                )
            )
            if i % 3 == 0:
                sent[f"p{i}"] = time.perf_counter()
                await ws.send(json.dumps({"type": "ping", "v": 1, "id": f"p{i}"}))
            i += 1
            await asyncio.sleep(max(0.0, start + i / 30.0 - time.perf_counter()))
        await asyncio.sleep(0.5)
        reader.cancel()
        await ws.send(json.dumps({"type": "leave", "v": 1}))
    return rtt


def phase(kind: str, port: int, codes: list[str], seconds: float, frames: list) -> dict:
    out: mp.Queue = mp.get_context("spawn").Queue()
    proc = None
    if kind != "idle":
        proc = mp.get_context("spawn").Process(target=attack, args=(kind, port, codes[1], seconds + 1, out))
        proc.start()
        time.sleep(1.0)  # the attack is under way before the measurement starts
    rtt = asyncio.run(legit_phone(f"ws://127.0.0.1:{port}/ws/capture", codes[0], seconds, frames))
    counts = {}
    if proc is not None:
        counts = out.get(timeout=60)
        proc.join(timeout=30)
    return {"kind": kind, "rtt": rtt, "counts": counts}


def stats(values: list[float]) -> dict:
    a = np.asarray(values) * 1000
    return {
        "n": len(a),
        "p50": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--repeat", type=int, default=1, help="idle/big/flood rounds")
    args = parser.parse_args()
    frames = [[{"keypoints": f}] for f in phone_frames(10.0, seed=1)]
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{tmp}/bench.db"
        bootstrap(url)
        port = free_port()
        server = start_server(url, port, int(os.environ.get("TAISO_ESTIMATION_PROCESSES", "2")), 60.0)
        try:
            base = f"http://127.0.0.1:{port}"
            token = httpx.post(f"{base}/api/auth/token", data={"username": "bench", "password": PASSWORD}).json()[
                "access_token"
            ]
            api = httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"}, timeout=30)
            ids = [
                api.post("/api/participants", json={"display_name": n, "consent": True}).json()["id"]
                for n in ("Legit", "Attacker")
            ]
            game = api.post("/api/sessions", json={"game": "exercise", "template": "pose1", "participants": ids}).json()
            codes = [p["join_code"] for p in game["players"]]
            results = [
                phase(kind, port, codes, args.seconds, frames)
                for _ in range(args.repeat)
                for kind in ("idle", "big", "flood")
            ]
        finally:
            server.terminate()
            server.wait(timeout=30)
    idle = {k: stats([v for r in results if r["kind"] == "idle" for v in r["rtt"][k]]) for k in ("ping", "ack")}
    print(
        f"{'phase':6} {'what':5} {'n':>5} {'p50 ms':>8} {'p95 ms':>8} {'p99 ms':>8} {'max ms':>8}"
        f" {'p99/idle':>9}  attack"
    )
    for kind in ("idle", "big", "flood"):
        counts = [r["counts"] for r in results if r["kind"] == kind]
        for what in ("ping", "ack"):
            s = stats([v for r in results if r["kind"] == kind for v in r["rtt"][what]])
            ratio = s["p99"] / idle[what]["p99"]
            flag = "" if kind == "idle" else (" ok" if ratio <= TARGET_RATIO else " ABOVE 2x")
            print(
                f"{kind:6} {what:5} {s['n']:5d} {s['p50']:8.1f} {s['p95']:8.1f} {s['p99']:8.1f} "
                f"{s['max']:8.1f} {ratio:8.2f}{flag}  {counts if what == 'ping' else ''}"
            )


if __name__ == "__main__":
    main()
