"""Typed game state and typed events (server/protocol/game_state.py, events.py): every event kind
has a data model, rooms check what they emit and show against them as they build it (a wrong field
fails there), what travels stays the dict they built, and the committed JSON Schema of a snapshot
holds one object per event kind and the games' states."""

from __future__ import annotations

import json
from typing import get_args

import jsonschema
import pytest
from pydantic import ValidationError

from server.estimation.templates import load_template
from server.games.boccia import BocciaRoom
from server.games.engine import GameRoom
from server.games.exercise import ExerciseRoom
from server.games.registry import make_room
from server.games.rhythm import RhythmRoom
from server.games.room import PlayerInfo
from server.games.whack_a_mole import WhackAMoleRoom
from server.protocol import game_state
from server.protocol.events import EVENT_DATA, event_data
from server.protocol.messages import EventKind, Snapshot
from server.protocol.schemas import DOCS_DIR


def test_every_event_kind_has_a_data_model() -> None:
    assert set(EVENT_DATA) == set(get_args(get_args(EventKind)[0])) | set(get_args(get_args(EventKind)[1]))


def test_a_wrong_field_fails_where_the_event_is_built() -> None:
    room = make_room("rhythm", session_id=1)
    assert isinstance(room, GameRoom)
    room.emit("gate_cue", 0, index=1, pose="arms_up", message="game.rhythm.cue")  # as the rhythm game does
    with pytest.raises(ValidationError, match="mesage"):
        room.emit("gate_cue", 0, index=1, pose="arms_up", mesage="game.rhythm.cue")
    with pytest.raises(ValidationError, match="index"):
        room.emit("gate_cue", 0, index="first", pose="arms_up", message="game.rhythm.cue")
    with pytest.raises(ValidationError, match="pose"):
        room.emit("gate_cue", 0, index=1, message="game.rhythm.cue")
    data = {"pose": None}
    assert event_data("pose_changed", data) is data  # what travels is the dict as built


def test_each_game_shows_a_state_of_its_model_and_a_wrong_key_fails() -> None:
    assert RhythmRoom.state_model is game_state.RhythmState
    assert WhackAMoleRoom.state_model is game_state.WhackAMoleState
    assert BocciaRoom.state_model is game_state.BocciaState
    for game in ("rhythm", "whack_a_mole"):
        room = make_room(game, session_id=1)
        room.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
        room.on_join(PlayerInfo(1, 101, "Ken"), 0.0)
        room.tick(1.0)
        _, state = room.state(1.0)
        assert type(room).state_model.model_validate(state)
        with pytest.raises(ValidationError):
            type(room).state_model.model_validate({**state, "tempo": 60})
        with pytest.raises(ValidationError):
            type(room).state_model.model_validate({**state, "round": "one"})


def test_the_exercise_room_shows_its_template() -> None:
    room = ExerciseRoom(1, load_template("arms_up"))
    room.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
    assert room.state(0.0)[1] == {"template": "arms_up"}
    assert [e.data for e in room.drain().events] == [{"participant": "Hana"}]


def test_the_committed_snapshot_schema_types_events_and_states() -> None:
    schema = json.loads((DOCS_DIR / "server.schema.json").read_text("utf-8"))
    validator = jsonschema.Draft202012Validator(schema)
    room = make_room("rhythm", session_id=1)
    room.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
    room.tick(1.0)
    players, state = room.state(1.0)
    events = [
        {"seq": 1, "kind": "player_joined", "player": 0, "data": {"participant": "Hana"}},
        {"seq": 2, "kind": "mole_hid", "player": None, "data": {"index": 3, "message": "game.mole.hid"}},
    ]
    snap = Snapshot(session=1, seq=1, t=1.0, game="rhythm", players=players, game_state=state, events=events)
    wire = json.loads(snap.model_dump_json())
    assert wire["game_state"] == state and wire["events"] == events  # key for key as built
    assert validator.is_valid(wire)
    assert not validator.is_valid({**wire, "events": [{**events[1], "data": {"index": "3", "message": "x"}}]})
    assert not validator.is_valid({**wire, "events": [{**events[0], "data": {}}]})
    assert not validator.is_valid({**wire, "game_state": {**state, "tracks": "none"}})
