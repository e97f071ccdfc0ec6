"""`taiso depth watch` as a process (issue 20): people tracking on a generated visit, reported to a
real server on loopback; a wrong token is a clear error. On SQLite only: the command's path does
not touch the database (test_depth_visitors.py covers both databases), and the scene takes ~30 s."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator

import pytest

from integration.serverkit import Deployment, deploy, fresh_database
from integration.test_depth_visitors import attract, new_watcher, today_row


@pytest.fixture(scope="module")
def deployment(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        dep = deploy(url)
        try:
            yield dep
        finally:
            dep.server.stop()


def test_taiso_depth_watch_reports_a_simulated_visit(deployment: Deployment) -> None:
    dep = deployment
    token = new_watcher(dep, "simulated")
    before = today_row(dep.ada) or {"visitors": 0, "interested": 0}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "server.cli",
            "depth",
            "watch",
            "--server",
            dep.server.http,
            "--token",
            token,
            "--simulated",
            "visit",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[:3] == ["person 0 arrived", "person 0 interested", "person 0 left"], done.stdout
    assert lines[-1] == "visitors counted: 1, interested: 1"
    row = today_row(dep.ada)
    assert row["visitors"] - before["visitors"] == 1 and row["interested"] - before["interested"] == 1
    assert not attract(dep)  # the visitor left
    refused = subprocess.run(
        [
            sys.executable,
            "-m",
            "server.cli",
            "depth",
            "watch",
            "--server",
            dep.server.http,
            "--token",
            "wrong",
            "--simulated",
            "visit",
            "--frames",
            "3",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert refused.returncode == 1 and "token_invalid" in refused.stderr and "Traceback" not in refused.stderr
