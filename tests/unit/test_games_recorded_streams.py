"""Games driven by a recorded stream through the real estimation pipeline (reduced SSGA budget).

tests/data/streams/arms_up_two_people.jsonl: two people calibrate (T-pose), then raise both arms
twice (the arms_up template). It is played twice in a row (the second time 8.5 s later), so that
the game has started when they raise their arms again.
"""

from functools import cache

import numpy as np
import pytest

from server.estimation.optimisers import SSGAConfig
from server.estimation.pipeline import PipelineConfig
from server.games.engine import COUNTDOWN_S
from server.games.rhythm import RhythmRoom, RhythmSettings
from server.games.simulation import Simulation, pipeline_events
from server.games.whack_a_mole import MoleSettings, WhackAMoleRoom
from server.protocol.stream import keypoint_array, read_stream

STREAM = "tests/data/streams/arms_up_two_people.jsonl"
REPEAT_S = 8.5
BUDGET = SSGAConfig(agents=60, iterations=120)  # below REALTIME_SSGA (100 x 250), to keep tests fast


@cache
def events(person: int):
    stream = read_stream(STREAM)
    cam = stream.header.cameras[0].intrinsics
    kps = np.array([keypoint_array(f.people[person]) for f in stream.frames])
    times = [f.t for f in stream.frames]
    config = PipelineConfig(ssga=BUDGET, intrinsics=(cam.fx, cam.fy, cam.cx, cam.cy))
    return tuple(pipeline_events(np.concatenate([kps, kps]), times + [t + REPEAT_S for t in times], config))


def held_spans(evs, pose="arms_up"):
    """(start, end) of the runs of frames classified as `pose` for at least 0.8 s."""
    spans, start = [], None
    for prev, ev in zip((None, *evs), evs, strict=False):
        if ev.pose == pose and start is None:
            start = ev.t
        elif ev.pose != pose and start is not None:
            if prev.t - start >= 0.8:
                spans.append((start, prev.t))
            start = None
    return spans


def play_start(evs, latency):
    first_tracked = next(e.t for e in evs if e.status == "tracking")
    return first_tracked + latency + COUNTDOWN_S


@pytest.mark.parametrize(("pose", "passes"), [("arms_up", True), ("left_up", False)])
def test_recorded_arms_up_passes_arms_up_gates_only(pose, passes):
    evs = list(events(0))
    spans = [s for s in held_spans(evs) if s[0] > play_start(evs, 0.05) + 1.0]
    assert len(spans) >= 2  # the recording, estimated, holds arms_up twice after the start
    start = play_start(evs, 0.05)
    bpm = 60.0
    first, second = ((a + b) / 2 for a, b in spans[:2])
    fall = (first - start) * bpm / 60.0
    settings = RhythmSettings(
        tempo_bpm=bpm, gates=2, chart=(pose, pose), fall_beats=fall, beats_between=second - first, rounds=1
    )
    room = RhythmRoom(settings)
    sim = Simulation(room)
    sim.join(0)
    sim.feed({0: evs})
    sim.until(evs[-1].t + 5.0)
    result = sim.kinds("round_result", 0)[0].data
    assert result["passed"] == (2 if passes else 0)
    assert [o.template for o in sim.outcomes] == [pose, pose]
    if passes:
        assert all(o.pose_accuracy > 0.7 for o in sim.outcomes)


@pytest.mark.parametrize(("hole", "hits"), [((0, 1), 2), ((2, 0), 0)])
def test_two_recorded_people_raising_their_arms_together_hit_the_top_middle_mole(hole, hits):
    # both raise both arms: column player -> middle column, row player -> top row
    streams = {0: list(events(0)), 1: list(events(1))}
    room = WhackAMoleRoom(
        MoleSettings(moles=2, holes=(hole, hole), up_beats=6.0, min_up_beats=5.0, gap_beats=1.0, rounds=1)
    )
    sim = Simulation(room)
    sim.join(0)
    sim.join(1)
    sim.feed(streams)
    sim.until(streams[0][-1].t + 10.0)
    assert len(sim.kinds("mole_hit")) == hits and len(sim.kinds("mole_up")) >= 1
    if hits:
        assert sim.kinds("sync_result")[0].data["correlation"] > 0.5  # they move together
        assert all(o.reaction_time_s is not None for o in sim.outcomes)
    else:  # when the stream ends the players are no longer seen: the mole waits for them
        assert sim.kinds("mole_hid") and sim.kinds("room_paused")
