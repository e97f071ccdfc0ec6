"""The Godot display as a kiosk (docs/display.md): started with only the server's address it shows a
pairing code; staff attach it to a session with that code, it follows the session; staff move it
to the next session and it follows that one, to its end."""

from __future__ import annotations

import time
from pathlib import Path

from integration.serverkit import Deployment

from e2e.godotkit import Display


def wait_record(display: Display, check, timeout_s: float = 60) -> dict:
    deadline = time.monotonic() + timeout_s
    while not check(display.record):
        assert display.proc.poll() is None and time.monotonic() < deadline, (display.record, display.errors())
        time.sleep(0.2)
    return display.record


def test_a_kiosk_display_pairs_and_is_moved_to_the_next_session(deployment: Deployment, tmp_path: Path) -> None:
    ada = deployment.ada
    sessions = [ada.session([ada.participant(name)["id"]]) for name in ("Hana", "Kenji")]
    display = Display(tmp_path, f"--server={deployment.server.ws}", "--exit-on=msg_ended", "--timeout=120", "--lang=en")
    record = wait_record(display, lambda r: len(r.get("pairing_code") or "") == 6)
    code = record["pairing_code"]
    assert record["screens"][-1] == "pairing"
    r = ada.post(f"/api/sessions/{sessions[0]['id']}/displays", json={"code": code})
    assert r.status_code == 200, r.text
    wait_record(display, lambda r: "live" in r.get("connection", []))
    display.wait_screen("lobby")
    ada.post(f"/api/sessions/{sessions[1]['id']}/displays", json={"code": code})  # the next class
    wait_record(display, lambda r: r.get("paired_session") == sessions[1]["id"] and r["connection"].count("live") == 2)
    wait_record(display, lambda r: "Kenji" in r.get("shown", {}).get("names", []))  # its lobby is drawn
    assert ada.post(f"/api/sessions/{sessions[1]['id']}/end").status_code in (200, 204)
    status, record = display.wait(timeout_s=60)
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["screens"][:2] == ["pairing", "pairing"]  # waiting for the server, then its code
    assert record["connection"] == ["connecting", "live", "connecting", "live", "ended"], record
    assert record["pairing_code"] == code
    assert record["paired_session"] == sessions[1]["id"]
    assert [n for n in record["shown"]["names"] if n] == ["Hana", "Kenji"]  # names before anyone joined
    assert record["screens"][-1] == "msg_ended"  # the second session's end (nobody played in it)
    assert (tmp_path / "display-pairing.png").stat().st_size > 10_000
    display.keep_screenshots(only=("pairing",))
