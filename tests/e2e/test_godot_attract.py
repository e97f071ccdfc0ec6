"""The big screen's attract mode (issue 20, docs/depth.md): a depth watcher reports someone lingering
and an idle kiosk display (its pairing screen, or a session's lobby) invites them with "Come and
join us!"; it goes back when they leave, and a screen of the session takes over from it."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import httpx
import numpy as np
from integration.serverkit import Deployment, join, keypoints_message, recv_until, send, synthetic_stream

from e2e.godotkit import Display
from e2e.test_godot_pairing import wait_record


class Watcher:
    """A depth watcher in software: reports every second (as `taiso depth watch` does at least every
    2 s) how many people are interested now, over HTTP on loopback."""

    def __init__(self, dep: Deployment, name: str):
        r = dep.ada.post("/api/depth-watchers", json={"name": name})
        assert r.status_code == 201, r.text
        self.url, self.token = f"{dep.server.http}/api/depth-watchers/report", r.json()["token"]
        self.interested, self._stop = 0, threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            body = {"in_view": self.interested, "interested": self.interested}
            r = httpx.post(self.url, json=body, headers={"Authorization": f"Bearer {self.token}"}, timeout=10)
            assert r.status_code == 200, r.text
            self._stop.wait(1.0)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


def yellow_share(png: Path) -> float:
    """Share of the picture in the title's yellow (Ui.YELLOW #f0e442): the invitation is drawn."""
    image = cv2.imread(str(png))
    near = np.abs(image.astype(int) - [0x42, 0xE4, 0xF0]).sum(axis=2) < 60
    return float(near.mean())


def test_the_invitation_in_japanese(deployment: Deployment, tmp_path: Path) -> None:
    # first: the displays share their key file (user://), and the next test attaches it to a session
    watcher = Watcher(deployment, "hall ja")
    watcher.interested = 1
    display = Display(tmp_path, f"--server={deployment.server.ws}", "--exit-on=attract", "--timeout=90", "--lang=ja")
    try:
        status, record = display.wait(timeout_s=100)
    finally:
        watcher.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    assert record["locale"].startswith("ja") and record["screens"][-1] == "attract"
    assert yellow_share(tmp_path / "display-attract.png") > 0.002
    display.keep_screenshots(suffix="-ja", only=("attract",))


def test_an_idle_display_invites_whoever_lingers(deployment: Deployment, tmp_path: Path) -> None:
    ada = deployment.ada
    session = ada.session([ada.participant("Hana")["id"]])
    watcher = Watcher(deployment, "hall")
    display = Display(tmp_path, f"--server={deployment.server.ws}", "--exit-on=results", "--timeout=150", "--lang=en")
    header, frames = synthetic_stream("pose1")
    try:
        code = wait_record(display, lambda r: len(r.get("pairing_code") or "") == 6)["pairing_code"]
        watcher.interested = 1
        display.wait_screen("attract")
        watcher.interested = 0  # they walked on
        display.wait_screen("pairing", times=3)  # waiting for the server, its code, and back to it
        assert ada.post(f"/api/sessions/{session['id']}/displays", json={"code": code}).status_code == 200
        display.wait_screen("lobby")
        watcher.interested = 1
        display.wait_screen("attract", times=2)  # in front of the session's lobby too
        time.sleep(1.0)  # the screenshot of the attract screen
        # the person joins with a phone and starts: the game's screen takes over while they still linger
        ws, welcome = join(
            deployment.server,
            session["players"][0]["join_code"],
            camera=header.cameras[0].model_dump(exclude_none=True),
        )
        assert welcome["type"] == "welcome", welcome
        for line in frames:
            send(ws, keypoints_message(line))
            recv_until(ws, "ack")
            if "exercise" in display.record.get("screens", []):
                break
        display.wait_screen("exercise")
        time.sleep(3.5)  # attract is still reported: the exercise screen stays
        assert ada.post(f"/api/sessions/{session['id']}/end").status_code in (200, 204)
        status, record = display.wait(timeout_s=60)
        ws.close()
    finally:
        watcher.stop()
    assert status == 0 and not display.errors(), (record, display.errors())
    screens = record["screens"]
    assert screens[:6] == ["pairing", "pairing", "attract", "pairing", "lobby", "attract"], screens
    assert "attract" not in screens[6:] and "exercise" in screens[6:] and screens[-1] == "results", screens
    assert yellow_share(tmp_path / "display-attract.png") > 0.002
    display.keep_screenshots(only=("attract",))
