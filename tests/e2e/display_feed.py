"""A stand-in `/ws/display` for the Godot display tests: a small WebSocket server on loopback that
plays scripted messages, one script per connection.

`game_feed` makes game snapshots from the real game rooms (server/games) driven by simulated
players (server.games.simulation.Bots) on a simulated clock, shaped like the hub's `snapshot`
messages (docs/protocol.md): two players who play well, which recorded streams cannot give."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable

from websockets.exceptions import ConnectionClosed
from websockets.sync.server import ServerConnection, serve

from server.estimation.pipeline import PoseEvent
from server.estimation.poses import REST
from server.games.engine import Phase
from server.games.registry import make_room
from server.games.room import PoseInput
from server.games.simulation import Bots, Simulation
from server.games.whack_a_mole import COLUMN_POSES, ROW_POSES
from server.protocol.messages import FrameRef

NAMES = {0: "Hana", 1: "Kenji"}
STEP_S = 0.1

# A script step: ("send", message) | ("sleep", seconds) | ("close", code[, reason]) | ("hold",) (stay open).
Step = tuple


def rhythm_follower(room, slot, now):  # a Bots policy
    track = room.tracks.get(slot)
    if track is None or room.phase is not Phase.PLAY:
        return REST
    for gate in track.gates[: track.spawned]:
        to_arrival = (gate.arrive_beat - track.beat) * 60.0 / track.tempo
        if to_arrival >= -0.5:
            return gate.pose if to_arrival <= 1.6 else REST
    return REST


def mole_partner(room, slot, now):  # a Bots policy
    mole = room.moles[-1] if room.moles and room.moles[-1].result is None else None
    if room.phase is not Phase.PLAY or mole is None or room.pair is None or now - mole.popped_at < 2.0:
        return REST
    return COLUMN_POSES[mole.col] if slot == room.pair[0].slot else ROW_POSES[mole.row]


def game_feed(game: str, seconds: float) -> list[dict]:
    """Snapshots every STEP_S of a real `game` room with two simulated players, lobby to results."""
    options = {"rounds": 1, "gates": 4} if game == "rhythm" else {"rounds": 1, "moles": 3}
    live = make_room(game, 1, seed=1, options=options)
    sim = Simulation(live, collect=False)
    policy = rhythm_follower if game == "rhythm" else mole_partner
    snapshots, seq, now = [], 0, 0.0

    def snap(now: float) -> None:
        nonlocal seq
        live.tick(now)  # as the hub does: tick, number the events, then the state
        events = []
        for kind, slot, data in live.drain().events:
            seq += 1
            events.append({"seq": seq, "kind": kind, "player": slot, "data": data})
        players, state = live.state(now)
        snapshots.append(
            {
                "type": "snapshot",
                "v": 1,
                "session": 1,
                "seq": len(snapshots) + 1,
                "t": now,
                "game": game,
                "players": [p.model_dump(mode="json") for p in players],
                "game_state": json.loads(json.dumps(state)),
                "events": events,
            }
        )

    for _ in range(20):  # an empty lobby for 2 s
        snap(now)
        now += STEP_S
    for slot, name in NAMES.items():
        sim.join(slot, now, name)
    bots = Bots(sim, dict.fromkeys(NAMES, policy), seed=1)
    for _ in range(5):
        snap(now)
        now += STEP_S
    for k in range(1, 21):  # a slow T-pose calibration, 2 s
        for slot in NAMES:
            ref = FrameRef(camera="cam0", frame=k, t=now)
            live.on_pose(PoseInput(slot, ref, PoseEvent(now, "calibrating", k / 21)), now)
        snap(now)
        now += STEP_S
    while now < seconds:
        now = bots.run(now, now + STEP_S)
        snap(now)
        if live.phase is Phase.FINISHED:
            break
    return snapshots


def paced(messages: list[dict], speed: float) -> list[Step]:
    """Send `messages` at their `t` spacing divided by `speed`."""
    steps: list[Step] = []
    for previous, message in zip([None, *messages], messages, strict=False):
        if previous is not None:
            steps.append(("sleep", max(0.0, (message["t"] - previous["t"]) / speed)))
        steps.append(("send", message))
    return steps


def subscribed(game: str) -> dict:
    return {
        "type": "subscribed",
        "v": 1,
        "session": 1,
        "game": game,
        "snapshot_hz": 10.0,
        "grace_s": 30.0,
        "replayed": 0,
    }


class FeedServer:
    """Connection k gets scripts[k] (the last script again for later ones); keeps each subscribe."""

    def __init__(self, scripts: list[list[Step]]):
        self.scripts = scripts
        self.subscribes: list[dict] = []
        self._lock = threading.Lock()
        self._server = serve(self._handle, "127.0.0.1", 0)
        self.port = self._server.socket.getsockname()[1]
        self.url = f"ws://127.0.0.1:{self.port}"
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()

    def _handle(self, ws: ServerConnection) -> None:
        try:
            first = json.loads(ws.recv(timeout=10))
            with self._lock:
                self.subscribes.append(first)
                script = self.scripts[min(len(self.subscribes), len(self.scripts)) - 1]
            for step in script:
                self._run(ws, step)
        except (ConnectionClosed, TimeoutError):
            pass

    @staticmethod
    def _run(ws: ServerConnection, step: Step) -> None:
        actions: dict[str, Callable[[], None]] = {
            "send": lambda: ws.send(step[1] if isinstance(step[1], str) else json.dumps(step[1])),
            "sleep": lambda: time.sleep(step[1]),
            "close": lambda: ws.close(*step[1:]),
            "drop": lambda: ws.socket.close(),
            "hold": lambda: ws.recv(timeout=600),
        }
        actions[step[0]]()

    def stop(self) -> None:
        self._server.shutdown()
        self._thread.join(timeout=10)
