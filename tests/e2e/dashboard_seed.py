"""Weeks of results made the way the server makes them: `taiso synth` renders a stream per week
(pixel noise shrinking week by week, so the movement gets closer to the template: a downward
DTW trend), and `taiso replay`'s phone client plays each through the live server's /ws/capture.

The server stamps a result with its own clock when the repetition ends and has no way to backdate,
so while a week's sessions are replayed the exercise room's clock (`exercise_room.utcnow`, the
only clock results are stamped with) reads that many weeks ago. Everything else — sessions, join
codes, estimation, scoring, the database writes — is the live server's own.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from integration.serverkit import Deployment

from server import cli
from server.realtime import exercise_room
from server.realtime.phone_client import replay

TEMPLATE = "pose1"


@dataclass(frozen=True)
class Seeded:
    participant: dict
    weeks: int
    sessions: list[dict]  # in the order they were played, oldest first
    noise_px: list[float]  # per week, oldest first


def synth(out: Path, noise_px: float, seed: int) -> Path:
    assert cli.main(["synth", TEMPLATE, "-o", str(out), "--noise", str(noise_px), "--seed", str(seed)]) == 0
    return out


def seed_weeks(dep: Deployment, participant: dict, tmp: Path, weeks: int = 6,
               days: tuple[int, ...] = (1, 3)) -> Seeded:
    """Sessions on `days` (0 = Monday) of each of the last `weeks` weeks, oldest first."""
    noise = [round(20.0 - 19.5 * w / (weeks - 1), 2) for w in range(weeks)]
    this_monday = datetime.now(UTC).replace(hour=10, minute=0, second=0, microsecond=0)
    this_monday -= timedelta(days=this_monday.weekday())
    played = []
    with pytest.MonkeyPatch.context() as patch:
        for week in range(weeks):
            for i, day in enumerate(days):
                when = this_monday - timedelta(weeks=weeks - 1 - week) + timedelta(days=day)
                shift = datetime.now(UTC) - when
                patch.setattr(exercise_room, "utcnow", lambda shift=shift: datetime.now(UTC) - shift)
                stream = synth(tmp / f"week{week}-{i}.jsonl", noise[week], seed=week * 10 + i)
                session = dep.ada.session([participant["id"]], template=TEMPLATE)
                code = session["players"][0]["join_code"]
                report = asyncio.run(replay(stream, f"{dep.server.ws}/ws/capture", code, lockstep=True))
                assert report.acked == report.sent > 0, report
                assert dep.ada.post(f"/api/sessions/{session['id']}/end").status_code == 200
                played.append(session)
    return Seeded(participant, weeks, played, noise)
