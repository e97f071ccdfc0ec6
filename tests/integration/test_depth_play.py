"""A depth camera as a player (issue 20): a generated person doing an exercise in front of a depth
camera joins a session over /ws/capture like a phone (`taiso depth play`), the real server on
loopback turns the projected keypoints into repetitions, and the results are stored. On SQLite
only: the results' path is the phones' (tested on both databases); the skeleton fit is slow."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator

import pytest

from integration.serverkit import Deployment, deploy, fresh_database, stored_results
from server.cli import main
from server.commands.depth import EMPTY_FRAMES, frames_of, simulated_source
from server.realtime.depth_player import play

FPS = 6.0  # the skeleton fit manages a few frames a second here; a slow camera is what it can follow


@pytest.fixture(scope="module")
def deployment(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        dep = deploy(url)
        try:
            yield dep
        finally:
            dep.server.stop()


def test_a_depth_player_exercises_in_a_session_and_the_results_are_stored(deployment: Deployment) -> None:
    ada = deployment.ada
    person = ada.participant("Depth player")
    game = ada.session([person["id"]], template="pose2")  # arms forward and back, as raise_forward
    source = simulated_source("raise_forward", frames=EMPTY_FRAMES + 14 + int(3 * 3.0 * FPS), fps=FPS)
    report = asyncio.run(
        play(
            frames_of(source, None, live=False),
            source.intrinsics,
            deployment.server.ws + "/ws/capture",
            game["players"][0]["join_code"],
        )
    )
    assert report.replay.errors == [] and report.replay.acked == report.frames == source._frames
    assert report.statuses.get("learning_background") == EMPTY_FRAMES  # the empty room first
    assert report.statuses.get("tracking", 0) >= 3 * 3.0 * FPS
    assert report.replay.statuses.get("tracking", 0) >= 3 * 3.0 * FPS  # the server tracked the keypoints
    rows = stored_results(deployment, game["id"], at_least=1)
    assert rows and all(r.participant_id == person["id"] and r.template == "pose2" for r in rows)
    assert len(rows) <= 3  # three swings: at most three repetitions
    progress = ada.get(f"/api/participants/{person['id']}/progress").json()
    assert progress, progress


def test_depth_play_refuses_clearly(deployment: Deployment, capsys) -> None:
    args = ["depth", "play", "--server", deployment.server.http, "--simulated", "raise_forward", "--frames", "2"]
    assert main([*args, "--code", "000000"]) == 1
    assert "join_code_unknown" in capsys.readouterr().err
    assert main([*args[:3], "http://127.0.0.1:1", *args[4:], "--code", "000000"]) == 1
    assert "Traceback" not in capsys.readouterr().err
