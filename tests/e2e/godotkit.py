"""Runs the Godot display client (clients/godot) in scripts/godot's chroot with its test entry point
(clients/godot/scripts/probe.gd) and reads what it recorded."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from integration.serverkit import Deployment, deploy, fresh_database

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "godot"
CHROOT = Path(os.environ.get("TAISO_GODOT_CHROOT", Path.home() / ".cache/taiso/godot-chroot"))
SCREENSHOTS = ROOT / "docs" / "screenshots"


def require_godot() -> None:
    """scripts/test sets the runtime up; without it (e.g. a bare pytest run) the tests are skipped."""
    if not (CHROOT / ".taiso-ready").exists():
        pytest.skip("the Godot runtime is not set up (run scripts/godot)")


@pytest.fixture(scope="module")
def deployment(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    """A live server on SQLite at the default snapshot rate (60 Hz), for a display to watch."""
    require_godot()
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        dep = deploy(url, snapshot_hz=60.0)
        try:
            yield dep
        finally:
            dep.server.stop()


class Display:
    """The display client on its own process: `out` is mounted at /out (record, screenshots, log).
    With `screenshots` it renders for real (OpenGL compatibility renderer, Mesa, Xvfb)."""

    def __init__(self, out: Path, *args: str, screenshots: bool = True):
        require_godot()
        out.mkdir(parents=True, exist_ok=True)
        self.out = out
        user = ["--record=/out/record.json", *args] + (["--shots=/out"] if screenshots else [])
        engine = (
            ["--path", "/project", "--rendering-driver", "opengl3"]
            if screenshots
            else ["--headless", "--path", "/project"]
        )
        self.log = open(out / "godot.log", "w")  # noqa: SIM115 - closed in wait()
        self.proc = subprocess.Popen(
            [str(SCRIPT), "xrun" if screenshots else "run", *engine, "--", *user],
            env={**os.environ, "TAISO_GODOT_OUT": str(out)},
            stdout=self.log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    @property
    def record(self) -> dict:
        try:
            return json.loads((self.out / "record.json").read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return {}

    def wait_screen(self, screen: str, timeout_s: float = 60, times: int = 1) -> None:
        """Until the display has shown `screen` (`times` times)."""
        deadline = time.monotonic() + timeout_s
        while self.record.get("screens", []).count(screen) < times:
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"the display never showed {screen}: {self.record}\n{self.errors()}")
            time.sleep(0.2)

    def wait(self, timeout_s: float = 120) -> tuple[int, dict]:
        try:
            status = self.proc.wait(timeout=timeout_s)
        finally:
            if self.proc.poll() is None:  # its own process group: Godot, Xvfb and the chroot's shell
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
            self.log.close()
        return status, self.record

    def errors(self) -> list[str]:
        """GDScript errors in the log (a script that failed to load, a runtime error)."""
        if not self.log.closed:
            self.log.flush()
        return [
            line
            for line in (self.out / "godot.log").read_text().splitlines()
            if "SCRIPT ERROR" in line or "Parse Error" in line
        ]

    def keep_screenshots(self, suffix: str = "", only: tuple[str, ...] = ()) -> None:
        """TAISO_SCREENSHOTS=1: copy this run's screenshots (those of the screens `only`, if given)
        into docs/screenshots as display-SCREEN{suffix}.png."""
        if os.environ.get("TAISO_SCREENSHOTS") == "1":
            for png in self.out.glob("display-*.png"):
                if not only or png.stem.removeprefix("display-") in only:
                    (SCREENSHOTS / f"{png.stem}{suffix}.png").write_bytes(png.read_bytes())


def replay_phone(deployment: Deployment, stream: Path, code: str, stay: bool = True) -> subprocess.Popen:
    """A phone replaying `stream` into the session of join code `code` (`taiso replay`); with
    `stay` it stays connected after the stream's end, as a player who stands still."""
    return subprocess.Popen(
        [sys.executable, "-m", "server.cli", "replay", str(stream), "--url", deployment.server.ws + "/ws/capture",
         "--code", code, *(["--stay"] if stay else [])],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )  # fmt: skip
