"""The one room model (server/games/room.py): every room implements it, the clock is the hub's
explicit tick, and the session's event stream numbers every kind."""

from server.games.boccia import BocciaRoom
from server.games.exercise import ExerciseRoom
from server.games.registry import ROOM_FACTORIES, make_room
from server.games.rhythm import RhythmRoom
from server.games.room import PlayerInfo, Room
from server.games.whack_a_mole import WhackAMoleRoom
from server.realtime.event_stream import EventStream


def test_every_game_is_a_room_of_the_one_model():
    assert all(issubclass(cls, Room) for cls in (ExerciseRoom, RhythmRoom, WhackAMoleRoom, BocciaRoom))
    assert set(ROOM_FACTORIES) == {"exercise", "rhythm", "whack_a_mole", "boccia"}


def test_the_clock_runs_on_the_hubs_tick_and_state_only_reads():
    room = make_room("rhythm", session_id=1)
    room.on_join(PlayerInfo(0, 100, "Hana"), 0.0)
    ticks = room.ticks
    room.state(1.0)
    assert room.ticks == ticks  # reading the state runs no tick
    room.tick(1.0)
    assert room.ticks - ticks == round(1.0 * room.tick_hz)
    kinds = [e.kind for e in room.drain().events]
    assert kinds[:2] == ["player_joined", "phase_changed"]  # the lobby left on a tick, no input needed


def test_the_event_stream_numbers_every_kind_without_gaps_and_replays_from_a_cursor():
    stream = EventStream(size=4)
    for kind in ("player_joined", "phase_changed", "countdown", "round_started", "gate_passed"):
        stream.add(kind, 0, {})
    assert stream.seq == 5
    assert [(e.seq, e.kind) for e in stream.since(2)] == [(3, "countdown"), (4, "round_started"), (5, "gate_passed")]
    assert [e.seq for e in stream.since(0)] == [2, 3, 4, 5]  # only the last `size` are kept
    assert stream.cursor(None) == 5 and stream.cursor(3) == 3 and stream.cursor(99) == 5
