"""Weeks of results made the way the server makes them: a synthetic stream is rendered per
session (server/estimation/synthetic.py, as `taiso synth` does) with pixel noise shrinking and the
range of motion widening week by week — the movement gets closer to the template (a downward DTW
trend) and wider (an upward range-of-motion trend) — and `taiso replay`'s phone client plays each
through the live server's /ws/capture, where the server estimates, scores and stores it.

The server stamps a result with its own clock when the repetition ends and has no way to backdate,
so while a week's sessions are replayed the exercise room's clock (`games.exercise.utcnow`, the
only clock results are stamped with) reads that many weeks ago. Everything else — sessions, join
codes, estimation, scoring, the database writes — is the live server's own.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from integration.serverkit import Deployment

from server.estimation.synthetic import Camera, render, scaled_motion, to_stream, tpose_lead_in
from server.estimation.templates import load_template
from server.games import exercise as exercise_room
from server.protocol.stream import write_stream
from server.realtime.phone_client import replay

TEMPLATE = "arms_up"  # raises both arms sideways: θ3 of each arm moves (docs/templates.md)
REPEATS = 2  # the first repetition includes the move from the T-pose; the second is the exercise alone


@dataclass(frozen=True)
class Seeded:
    participant: dict
    weeks: int
    sessions: list[dict]  # in the order they were played, oldest first
    noise_px: list[float]  # per week, oldest first
    motion_scale: list[float]  # per week, oldest first: the share of the template's range of motion


def synth(out: Path, noise_px: float, seed: int, scale: float = 1.0, template: str = TEMPLATE) -> Path:
    """A one-phone stream as `taiso synth TEMPLATE --repeat 2` writes it, with the template's range
    of motion times `scale` (server.estimation.synthetic.scaled_motion)."""
    tpl = load_template(template)
    motion = scaled_motion(tpl.angles, scale)
    angles = np.concatenate([tpose_lead_in(motion[0], fps=tpl.fps)] + [motion] * REPEATS)
    person = render(angles, [Camera()], noise_px=noise_px, seed=seed)
    header, frames = to_stream(
        [person],
        [Camera()],
        tpl.fps,
        {
            "generator": "tests/e2e/dashboard_seed.py",
            "template": template,
            "noise_px": noise_px,
            "motion_scale": scale,
            "seed": seed,
        },
    )
    write_stream(out, header, frames)
    return out


def seed_weeks(dep: Deployment, participant: dict, tmp: Path, weeks: int = 6, days: tuple[int, ...] = (1, 3)) -> Seeded:
    """Sessions on `days` (0 = Monday) of each of the `weeks` weeks before this one, oldest first
    (this week's days may still be ahead: on a Monday none of them has come)."""
    noise = [round(20.0 - 19.5 * w / (weeks - 1), 2) for w in range(weeks)]
    scale = [round(0.5 + 0.5 * w / (weeks - 1), 2) for w in range(weeks)]
    last_monday = datetime.now(UTC).replace(hour=10, minute=0, second=0, microsecond=0)
    last_monday -= timedelta(days=last_monday.weekday(), weeks=1)
    played = []
    with pytest.MonkeyPatch.context() as patch:
        for week in range(weeks):
            for i, day in enumerate(days):
                when = last_monday - timedelta(weeks=weeks - 1 - week) + timedelta(days=day)
                shift = datetime.now(UTC) - when
                patch.setattr(exercise_room, "utcnow", lambda shift=shift: datetime.now(UTC) - shift)
                stream = synth(tmp / f"week{week}-{i}.jsonl", noise[week], seed=week * 10 + i, scale=scale[week])
                session = dep.ada.session([participant["id"]], template=TEMPLATE)
                code = session["players"][0]["join_code"]
                report = asyncio.run(replay(stream, f"{dep.server.ws}/ws/capture", code, lockstep=True))
                assert report.acked == report.sent > 0, report
                assert dep.ada.post(f"/api/sessions/{session['id']}/end").status_code == 200
                played.append(session)
    return Seeded(participant, weeks, played, noise, scale)
