"""Contract tests: the recorded exercise streams in tests/data/streams/ (those naming a template;
the boccia throwers are played by the boccia tests) replayed as phones against a live server
(real uvicorn, real sockets), with a display connected. What the display receives must be
schema-valid, complete, in order and deterministic for a fixed seed; the database must hold one
result per finished repetition, matching what the display was told."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import jsonschema
import pytest
from integration.serverkit import Deployment, DisplayRecorder
from sqlalchemy import select

from server.db.engine import make_engine, session_factory
from server.db.models import ExerciseResult
from server.protocol.schemas import DOCS_DIR
from server.protocol.stream import read_stream
from server.realtime.phone_client import replay


def _names_a_template(path: Path) -> bool:
    with path.open(encoding="utf-8") as f:
        return "template" in json.loads(f.readline()).get("meta", {})


STREAMS = sorted(p for p in (Path(__file__).parents[1] / "data" / "streams").glob("*.jsonl") if _names_a_template(p))
SERVER_SCHEMA = jsonschema.Draft202012Validator(json.loads((DOCS_DIR / "server.schema.json").read_text("utf-8")))


def test_there_are_recorded_streams() -> None:
    assert len(STREAMS) >= 3


def _run(dep: Deployment, path: Path, seed: int) -> tuple[dict, DisplayRecorder, object]:
    stream = read_stream(path)
    template = stream.header.meta["template"]
    person = dep.ada.participant(f"Replay {path.stem}")
    game = dep.ada.session([person["id"]], template=template, seed=seed)
    display = DisplayRecorder(dep.server, game)
    report = asyncio.run(replay(path, dep.server.ws + "/ws/capture", game["players"][0]["join_code"], lockstep=True))
    display.wait_for(lambda e: e["kind"] == "player_left")
    ended = dep.ada.post(f"/api/sessions/{game['id']}/end")
    assert ended.status_code == 200
    display.wait_for(lambda e: e["kind"] == "session_ended")
    display.close()
    return game, display, report


def _comparable(events: list[dict]) -> list[tuple]:
    return [(e["seq"], e["kind"], e["player"], json.dumps(e["data"], sort_keys=True)) for e in events]


@pytest.mark.parametrize("path", STREAMS, ids=[p.stem for p in STREAMS])
def test_replayed_stream_reaches_display_and_database(deployment: Deployment, path: Path) -> None:
    stream = read_stream(path)
    primary = stream.header.cameras[0].id
    game, display, report = _run(deployment, path, seed=7)
    assert report.sent == len(stream.frames) and report.dropped == 0
    assert report.acked == report.sent and not report.errors
    messages = display.messages
    for msg in messages:
        SERVER_SCHEMA.validate(msg)
    snapshots = display.snapshots
    seqs = [s["seq"] for s in snapshots]
    assert seqs == sorted(set(seqs))  # in order (a slow display may skip some, never events)
    events = display.events()
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))  # complete, in order
    kinds = [e["kind"] for e in events]
    # tracking starts at once (no T-pose gate); a repetition starts when the movement does, so a
    # pose may be classified before it (issue 15, issue 18)
    assert kinds[:2] == ["player_joined", "calibrated"]
    assert "exercise_started" in kinds and kinds.index("exercise_started") < kinds.index("exercise_result")
    assert kinds[-2:] == ["player_left", "session_ended"]
    frames_seen = [
        s["players"][0]["last_frame"]["frame"] for s in snapshots if s["players"] and s["players"][0]["last_frame"]
    ]
    assert frames_seen == sorted(frames_seen)
    assert frames_seen[-1] == max(f.frame for f in stream.frames if f.camera == primary)
    results = [e["data"] for e in events if e["kind"] == "exercise_result"]
    with session_factory(make_engine(deployment.database_url))() as db:
        rows = list(
            db.scalars(
                select(ExerciseResult).where(ExerciseResult.session_id == game["id"]).order_by(ExerciseResult.id)
            )
        )
    assert len(rows) == len(results) >= 1
    for row, result in zip(rows, results, strict=True):
        assert row.template == stream.header.meta["template"] == result["template"]
        assert row.dtw_score == pytest.approx(result["dtw_score"]) and row.dtw_score >= 0
        assert row.frames == result["frames"] and 0 <= row.pose_accuracy <= 1
    summary = deployment.ada.get(f"/api/sessions/{game['id']}/summary").json()
    assert summary["exercises"] == len(rows)


@pytest.mark.parametrize("path", STREAMS[:1], ids=[p.stem for p in STREAMS[:1]])
def test_same_seed_same_events(deployment: Deployment, path: Path) -> None:
    _, first, _ = _run(deployment, path, seed=11)
    _, second, _ = _run(deployment, path, seed=11)
    assert _comparable(first.events()) == _comparable(second.events())
    _, other, _ = _run(deployment, path, seed=12)  # and the seed is really used
    scores = [[e["data"]["dtw_score"] for e in d.events() if e["kind"] == "exercise_result"] for d in (first, other)]
    assert scores[0] != scores[1]
