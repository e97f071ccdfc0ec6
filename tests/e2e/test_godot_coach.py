"""The exercise screen shows the movement (issue 18 item 6): a coach figure performs the session's
template — its arm angles from the server's /api/templates/NAME/motion through the display's arm
model — beside the player's own figure, with the exercise's title in the display's language."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from integration.serverkit import Deployment

from e2e.godotkit import ROOT, Display, replay_phone

STREAM = ROOT / "tests" / "data" / "streams" / "pose2_forward.jsonl"


def test_the_motion_endpoint_needs_no_sign_in(deployment: Deployment) -> None:
    r = httpx.get(f"{deployment.server.http}/api/templates/pose2/motion")
    assert r.status_code == 200
    body = r.json()
    assert body["title"] == {"en": "Arms forward and down", "ja": "腕を前へ上げ下げ"}
    assert body["fps"] == 15.0 and all(len(f) == 2 and len(f[0]) == 4 for f in body["angles"])
    assert max(f[0][1] for f in body["angles"]) > 1.3  # θ2 swings forward to 1.4 rad
    assert httpx.get(f"{deployment.server.http}/api/templates/nope/motion").status_code == 404


@pytest.mark.parametrize(("lang", "title"), [("ja", "腕を前へ上げ下げ")])
def test_a_coach_figure_performs_the_template(deployment: Deployment, tmp_path: Path, lang: str, title: str) -> None:
    frames = len(httpx.get(f"{deployment.server.http}/api/templates/pose2/motion").json()["angles"])
    session = deployment.ada.session([deployment.ada.participant("Hana")["id"]], template="pose2")
    display = Display(
        tmp_path,
        f"--server={deployment.server.ws}",
        f"--session={session['id']}",
        f"--token={session['display_token']}",
        "--exit-on=exercise",
        "--timeout=150",
        f"--lang={lang}",
        "--shot-delay=exercise:1.3",
    )
    display.wait_screen("lobby")
    phone = replay_phone(deployment, STREAM, session["players"][0]["join_code"])
    try:
        status, record = display.wait(timeout_s=150)
    finally:
        phone.kill()
        phone.communicate()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["shown"]["coach"] == [title] and record["shown"]["coach_frames"] == [frames], record
    assert (tmp_path / "display-exercise.png").stat().st_size > 10_000
    display.keep_screenshots(suffix="-coach-ja", only=("exercise",))
