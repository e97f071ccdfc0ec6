"""`taiso boccia`: a simulated match to the end (simulated players, and recorded streams), stored in a
database; the hardware mode's argument checks and its clear errors without the BLE stack or a camera."""

import re
import sys

import cv2
import numpy as np
import pytest
from sqlalchemy import select

from server.cli import build_parser, main
from server.db.engine import make_engine, session_factory
from server.db.models import BocciaEnd, BocciaThrow, GameSession, Participant
from server.games.boccia import BocciaSettings
from server.protocol.stream import read_stream

STREAMS = ["tests/data/streams/boccia_thrower_a.jsonl", "tests/data/streams/boccia_thrower_b.jsonl"]


def _ends(out: str) -> list[tuple[int, int]]:
    return [(int(r), int(b)) for r, b in re.findall(r"^end \d+: red (\d+), blue (\d+)", out, re.M)]


def test_simulated_match_is_printed_and_stored(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'boccia.db'}"
    assert main(["boccia", "--sim", "--ends", "2", "--balls", "1", "--seed", "4", "--database-url", url]) == 0
    out = capsys.readouterr().out
    ends = _ends(out)
    assert len(ends) == 2
    red, blue = (sum(e[i] for e in ends) for i in (0, 1))
    assert f"total: red {red}, blue {blue}" in out
    winner = "red" if red > blue else "blue" if blue > red else None
    assert (f"winner: {winner}" if winner else "winner: none") in out
    session_id = int(re.search(r"stored as session (\d+)", out).group(1))
    with session_factory(make_engine(url))() as db:
        game = db.get(GameSession, session_id)
        assert game.game == "boccia" and game.options == {"ends": 2, "balls_per_side": 1} and game.status == "ended"
        players = {p.slot: p.participant_id for p in game.players}
        names = {p.id: p.display_name for p in db.scalars(select(Participant))}
        assert [names[players[s]] for s in (0, 1)] == ["Player 1", "Player 2"]
        throws = list(db.scalars(select(BocciaThrow).where(BocciaThrow.session_id == session_id)))
        rows = list(db.scalars(select(BocciaEnd).where(BocciaEnd.session_id == session_id).order_by(BocciaEnd.end_no)))
    assert sorted((t.end_no, t.ball, t.participant_id) for t in throws) == [
        (1, "blue1", players[1]),
        (1, "red1", players[0]),
        (2, "blue1", players[1]),
        (2, "red1", players[0]),
    ]
    assert [r.points for r in rows] == [max(e) for e in ends]
    for row, (r, b) in zip(rows, ends, strict=True):
        assert row.winner_participant_id == (players[0] if r > b else players[1] if b > r else None)
        assert row.winner_side == ("red" if r > b else "blue" if b > r else None)


def test_simulated_match_from_recorded_streams(capsys):
    assert main(["boccia", "--sim", *STREAMS, "--ends", "1", "--balls", "1", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert len(_ends(out)) == 1 and "winner:" in out
    assert "red: boccia_thrower_a:0" in out and "blue: boccia_thrower_b:0" in out
    assert re.search(r"^2 throws", out, re.M)


def test_synth_stream_holds_the_throws(tmp_path, capsys):
    path = tmp_path / "throws.jsonl"
    assert main(["boccia", "--synth-stream", str(path), "--throws", "2", "--seed", "5"]) == 0
    stream = read_stream(path)
    swings = stream.header.meta["swings"]
    assert len(swings) == 2 and all(0.2 <= s["strength"] <= 0.8 for s in swings)
    assert len(stream.frames) == int(re.search(r"wrote (\d+) frame lines", capsys.readouterr().out).group(1))


def _video(path, frames=3):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480), False)
    for _ in range(frames):
        writer.write(np.full((480, 640), 30, np.uint8))
    writer.release()
    return path


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robots", "AA,BB", "--balls", "1", "--camera", "0"], "--robots needs 3 addresses"),
        (["--robots", "AA,BB,CC", "--balls", "1"], "--robots needs --camera"),
        (["--robots", "AA,BB,CC", "--balls", "1", "--camera", "/nonexistent/court.avi"], "cannot open the camera"),
    ],
)
def test_hardware_arguments_are_checked(argv, message, capsys):
    assert main(["boccia", *argv]) == 1
    assert message in capsys.readouterr().err


def test_hardware_without_the_ble_stack_says_what_to_install(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "spherov2", None)  # as if not installed: import fails
    video = _video(tmp_path / "court.avi")
    assert main(["boccia", "--robots", "AA,BB,CC", "--balls", "1", "--camera", str(video)]) == 1
    assert "pip install 'taiso[robots]'" in capsys.readouterr().err


def test_modes_and_settings_are_checked(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["boccia"])  # one of --sim, --robots, --synth-stream
    assert "--sim" in capsys.readouterr().err
    assert main(["boccia", "--sim", "--ends", "0"]) == 2
    assert "game.error.boccia_ends" in capsys.readouterr().err
    args = build_parser().parse_args(["boccia", "--sim"])
    assert (args.ends, args.balls) == (BocciaSettings().ends, BocciaSettings().balls_per_side)
    text = build_parser()._subparsers._group_actions[0].choices["boccia"].format_help()
    assert "--robots ADDR,..." in text and "taiso boccia --sim --ends 2" in text
