"""The Godot display's boccia screen (clients/godot/scripts/boccia.gd).

- A live match through the real server on loopback: two players, each a phone replaying a
  rendered stream (a T-pose, then underarm throws, server.estimation.synthetic.throw_swing) that
  the server's estimation pipeline turns into arm angles and the room into throws; the robot balls
  are the room's simulated court. The display must go lobby → calibration → countdown → boccia →
  results and show, as the server's snapshots say, whose turn it is by name, the end, each side's
  points, and the last throw's distance to the jack. Headless: Mesa's software renderer would
  starve the server's estimation pipeline on a small machine.
- Court faults, in English and in Japanese: the real boccia room with simulated players
  (`Throwers`) on a simulated clock, played by a stand-in /ws/display (display_feed.py), so the
  camera can be made to go dark and a ball kicked off the court at chosen moments: the calm paused
  banner with its reason, the gentle messages, the dimmed ball. These runs make the screenshots.
The probe (clients/godot/scripts/probe.gd) records every distinct value of what the screen says
(`shown` in boccia.gd)."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from integration.serverkit import Deployment, DisplayRecorder

from e2e.display_feed import FeedServer, paced, subscribed
from e2e.godotkit import ROOT, Display, replay_phone, require_godot
from server.estimation.pipeline import PoseEvent
from server.estimation.poses import REST_ANGLES
from server.estimation.synthetic import Camera, render, throw_swing, to_stream, tpose_lead_in
from server.games.boccia import BocciaRoom, BocciaSettings
from server.games.boccia_rules import ThrowParams
from server.games.robots.camera import CameraFault
from server.games.room import PoseInput
from server.games.simulation import Simulation, Throwers
from server.protocol.messages import FrameRef
from server.protocol.stream import write_stream

SCRIPT = ROOT / "clients" / "godot" / "scripts" / "boccia.gd"
CATALOGUE = ROOT / "clients" / "godot" / "i18n" / "texts.csv"
STEP_S = 0.1


# ---- a live match through the real server ------------------------------------------------------
def thrower_stream(path: Path, strength: float, aim_deg: float, seconds: float, every_s: float, seed: int) -> None:
    """A phone's stream: 6 s at rest (both phones are connected before either player calibrates:
    boccia starts with whoever is ready), a T-pose (calibration), then an underarm throw every
    `every_s` seconds."""
    angles = [np.repeat(REST_ANGLES[None], 180, axis=0), tpose_lead_in(REST_ANGLES)]
    swing = throw_swing(ThrowParams().peak_for(strength), np.radians(aim_deg))
    rest = np.repeat(REST_ANGLES[None], max(0, int(every_s * 30) - len(swing)), axis=0)
    while sum(len(a) for a in angles) < seconds * 30:
        angles += [rest, swing]
    camera = Camera()
    header, frames = to_stream([render(np.concatenate(angles), [camera], noise_px=0.5, seed=seed)], [camera])
    write_stream(path, header, frames)


def centimetres(metres: float) -> set[int]:
    """What the display may print for a distance: the server sends metres to 0.1 mm, so a distance
    can end in exactly half a centimetre (1.145 m), which Python rounds to even and Godot away
    from zero, after a float parse that need not be Python's to the last bit (114 against 115
    was seen once)."""
    cm = metres * 100
    return {math.floor(cm), math.ceil(cm)} if abs(cm % 1 - 0.5) < 1e-6 else {round(cm)}


def test_the_display_follows_a_live_boccia_match(deployment: Deployment, tmp_path: Path) -> None:
    people = [deployment.ada.participant("Hana"), deployment.ada.participant("Kenji")]
    r = deployment.ada.post(
        "/api/sessions",
        json={
            "game": "boccia",
            "participants": [p["id"] for p in people],
            "seed": 2,
            "options": {"ends": 1, "balls_per_side": 1, "end_result_s": 4.0},
        },
    )
    assert r.status_code == 201, r.text
    session = r.json()
    streams = []
    for k, (strength, aim) in enumerate([(0.42, 0.0), (0.38, 6.0)]):
        streams.append(tmp_path / f"phone{k}.jsonl")
        thrower_stream(streams[-1], strength, aim, seconds=240, every_s=4.0, seed=k)
    display = Display(
        tmp_path / "godot",
        f"--server={deployment.server.ws}",
        f"--session={session['id']}",
        f"--token={session['display_token']}",
        "--exit-on=results",
        "--timeout=260",
        screenshots=False,
    )
    watcher = DisplayRecorder(deployment.server, session)
    phones = []
    try:
        display.wait_screen("lobby")
        # the phones start once the balls are aimed, so the streams' throws fall into the match
        watcher.wait_snapshot(lambda s: s["game_state"].get("court_status") == "ready", timeout=120)
        phones = [
            replay_phone(deployment, stream, p["join_code"])
            for stream, p in zip(streams, session["players"], strict=True)
        ]
        status, record = display.wait(timeout_s=300)
        last = watcher.wait_snapshot(lambda s: s["game_state"].get("phase") in ("results", "finished"), timeout=30)
    finally:
        for phone in phones:
            phone.kill()
        phone_logs = [phone.communicate()[0][-2000:] for phone in phones]
        watcher.close()
    assert status == 0 and not display.errors(), (record, display.errors(), phone_logs)
    assert record["screens"] == ["lobby", "calibration", "countdown", "boccia", "results"]
    states = [s["game_state"] for s in watcher.snapshots if s["game_state"].get("stage")]
    shown = record["shown"]
    # whose turn it is, by name, as the server said
    turns = {(t["participant"], t["jack"]) for t in (s.get("turn") for s in states) if t}
    assert ("Hana", True) in turns and ("Kenji", False) in turns
    assert "Hana throws the jack" in shown["headline"] and "Kenji's turn" in shown["headline"]
    assert "End 1 of 1" in shown["end"]
    # the last throw's distance to the jack, in centimetres, as the server measured it
    measured = {
        s["last_throw"]["distance_m"]
        for s in states
        if s.get("last_throw") and s["last_throw"].get("distance_m") is not None
    }
    assert measured, "no throw was measured"
    for metres in measured:
        texts = [f"{cm} cm from the jack" for cm in centimetres(metres)]
        assert any(t in shown_text for t in texts for shown_text in shown["last_throw"]), (metres, shown["last_throw"])
    # the points: the end's and the match's totals, as the server scored them
    final = last["game_state"]
    totals = final["totals"]
    assert final["ends_scored"] and max(totals.values()) >= 1
    for side, name in (("red", "Hana"), ("blue", "Kenji")):
        line = f"{side.title()} · {name} | Points: {totals[side]} | Per end: {final['ends_scored'][0]['points'][side]}"
        assert line in shown[side], (line, shown[side])
    end = final["ends_scored"][0]
    said = f"{end['side'].title()} scores {end['points'][end['side']]} in this end" if end["side"] else "No points"
    assert any(text.startswith(said) for text in shown["headline"]), (said, shown["headline"])
    # the results screen: each player's side's points and the match's outcome
    for slot, side in ((0, "red"), (1, "blue")):
        assert record["results"][str(slot)]["score"] == totals[side]
    winner = final["winner"]
    expected = "The match is a draw" if winner == "draw" else f"{winner.title()} wins the match!"
    assert expected in shown["winner"], (winner, shown["winner"])


# ---- court faults, from the real room on a simulated clock --------------------------------------
def fault_feed() -> list[dict]:
    """Snapshots of a one-end match of Hana (red) and Kenji (blue): the court camera goes dark for 3 s
    while Kenji is to throw, and his ball is kicked off the court while it rolls."""
    room = BocciaRoom(BocciaSettings(ends=1, balls_per_side=1, end_result_s=3.0), seed=3, court_thread=False)
    sim = Simulation(room, collect=False)
    snapshots: list[dict] = []
    now = 0.0

    def snap() -> None:
        room.tick(now)
        room.drain()
        players, state = room.state(now)
        snapshots.append(
            {
                "type": "snapshot",
                "v": 1,
                "session": 1,
                "seq": len(snapshots) + 1,
                "t": now,
                "game": "boccia",
                "players": [p.model_dump(mode="json") for p in players],
                "game_state": json.loads(json.dumps(state)),
                "events": [],
            }
        )

    def towards(ball: tuple[float, float], jack: tuple[float, float] = (1.8, 1.2)):  # Throwers' aim
        def aim(room: BocciaRoom, slot: int) -> tuple[float, float, str]:
            robot = "jack" if room.turn.jack else room._ball_for(room.turn.side)[0]
            return (*room.throw_towards(robot, jack if robot == "jack" else ball), "right")

        return aim

    for _ in range(10):
        snap()
        now += STEP_S
    for slot, name in enumerate(["Hana", "Kenji"]):
        sim.join(slot, now, name)
    throwers = Throwers(sim, {0: towards((1.75, 1.02)), 1: towards((1.95, 1.42))}, noise_rad=0.002, seed=3)
    for k in range(1, 21):
        for slot in (0, 1):
            ref = FrameRef(camera="cam0", frame=k, t=now)
            room.on_pose(PoseInput(slot, ref, PoseEvent(now, "calibrating", k / 21)), now)
        snap()
        now += STEP_S
    dark_done = kicked = False
    dark_until = rolling_since = None
    while now < 300 and room.stage != "over":
        now = throwers.run(now, now + STEP_S)
        state = room.snapshot(room.clock)[1]
        blue_turn = room.stage == "throw" and room.turn is not None and str(room.turn.side) == "blue"
        if blue_turn and not dark_done and dark_until is None:
            room.sim.camera.fault = CameraFault.DARK
            dark_until = now + 3.0
        if dark_until is not None and now >= dark_until:
            room.sim.camera.fault = CameraFault.NONE
            dark_until, dark_done = None, True
        if state["stage"] == "rolling" and (state["turn"] or {}).get("robot") == "blue1" and rolling_since is None:
            rolling_since = now
        if rolling_since is not None and now - rolling_since > 1.0 and not kicked:
            room.sim.world.push(room.sim.driver.index("blue1"), (0.0, 4.0))  # a foot kicks it off the court
            kicked = True
        snap()
    for _ in range(30):  # the results
        now = throwers.run(now, now + STEP_S)
        snap()
    return snapshots


@pytest.fixture(scope="module")
def faults() -> list[dict]:
    require_godot()
    return fault_feed()


@pytest.mark.parametrize("lang", ["en", "ja"])
def test_the_display_shows_court_faults_calmly(faults: list[dict], lang: str, tmp_path: Path) -> None:
    feed, states = faults, [s["game_state"] for s in faults]
    assert any(s.get("paused_reason") == "camera_dark" for s in states)
    # the screenshot: Japanese with the paused banner, English as Kenji's ball rolls after it
    play = next(s["t"] for s in feed if s["game_state"]["phase"] == "play")
    dark = next(s["t"] for s in feed if s["game_state"]["paused_reason"] == "camera_dark")
    rolling = next(s["t"] for s in feed if s["t"] > dark and s["game_state"]["stage"] == "rolling")
    moment = dark if lang == "ja" else rolling
    server = FeedServer([[("send", subscribed("boccia")), *paced(feed, speed=2.0), ("hold",)]])
    try:
        display = Display(
            tmp_path,
            f"--server={server.url}",
            "--session=1",
            "--token=t",
            "--exit-on=results",
            "--timeout=200",
            f"--lang={lang}",
            "--codes=482913,551204",
            f"--shot-delay=boccia:{(moment - play) / 2.0 + (0.5 if lang == 'ja' else 2.0):.1f}",
        )
        status, record = display.wait(timeout_s=230)
    finally:
        server.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"] == ["lobby", "calibration", "countdown", "boccia", "results"]
    assert record["locale"] == lang and record["font"].endswith(".ttf")  # a font with Japanese glyphs
    column = ["en", "ja"].index(lang)
    text = {key: texts[column].replace("\\n", "\n") for key, texts in catalogue().items()}
    red, blue = text["BOCCIA_SIDE_RED"], text["BOCCIA_SIDE_BLUE"]
    shown = record["shown"]
    assert text["BOCCIA_PAUSED"] + "\n" + text["BOCCIA_PAUSED_CAMERA_DARK"] in shown["banner"]
    assert "" in shown["banner"]  # and gone again once the camera recovered
    assert text["BOCCIA_TURN_JACK"] % "Hana" in shown["headline"] and text["BOCCIA_TURN"] % "Kenji" in shown["headline"]
    final = states[-1]
    assert final["totals"]["red"] >= 1
    assert text["BOCCIA_END_SCORED"] % (red, final["totals"]["red"]) in shown["headline"]
    assert f"{red} · Hana | {text['BOCCIA_POINTS'] % final['totals']['red']}" in " ".join(shown["red"])
    assert text["BOCCIA_LAST_THROW_DEAD"] % "Kenji" in shown["last_throw"]  # kicked off the court: dead
    assert any("blue1:dimmed" in balls for balls in shown["balls"])  # out of sight: dimmed where last seen
    assert any("red1:shown" in balls and "jack:shown" in balls for balls in shown["balls"])
    names = {
        "blue1": text["BOCCIA_BALL"] % (blue, 1),
        "red1": text["BOCCIA_BALL"] % (red, 1),
        "jack": text["BOCCIA_JACK"],
    }
    court = {
        (e["data"]["code"], e["data"]["robots"][0] if e["data"]["robots"] else "")
        for s in feed
        if s["game_state"]["phase"] == "play"
        for e in s["game_state"]["events"]
        if e["kind"] == "boccia_court" and f"BOCCIA_EVENT_{e['data']['code'].upper()}" in text
    }
    expected = {text[f"BOCCIA_EVENT_{code.upper()}"].replace("%s", names.get(robot, "")) for code, robot in court}
    expected = {line[:1].upper() + line[1:] for line in expected}
    assert expected and all(any(line in said for said in shown["message"]) for line in expected), (
        expected,
        shown["message"],
    )
    # each player in their side's colour on every screen that names them (the lobby too, and the results)
    colours = {"red": "d55e00", "blue": "56b4e9"}
    for side in ("red", "blue"):
        for slot in final["sides"][side]["slots"]:
            assert shown[f"colour_{slot}"] == [colours[side]], (slot, shown[f"colour_{slot}"])
    display.keep_screenshots("" if lang == "en" else f"-{lang}", only=("boccia",))


# ---- every boccia text in both languages ------------------------------------------------------
def catalogue() -> dict[str, list[str]]:
    with open(CATALOGUE, newline="") as f:
        return {row[0]: row[1:] for row in csv.reader(f)}


def test_every_boccia_text_is_in_english_and_japanese() -> None:
    """boccia.gd names most keys in tables (pause reasons, court events) or by side, which the lint
    test's `tr("KEY")` search does not see."""
    source = SCRIPT.read_text()
    wanted = set(re.findall(r'"(BOCCIA_[A-Z_]+)"', source)) | {"BOCCIA_SIDE_RED", "BOCCIA_SIDE_BLUE"}
    wanted -= {"BOCCIA_SIDE_"}
    texts = catalogue()
    assert len(wanted) > 40 and wanted <= set(texts), sorted(wanted - set(texts))
    for key in wanted:
        en, ja = texts[key]
        assert en and ja, key
        assert re.findall(r"%[sd]", en) == re.findall(r"%[sd]", ja), key  # same placeholders, same order
