"""Test kit for the community server: a real uvicorn on a free loopback port, a database per test
module (SQLite file, and PostgreSQL when TAISO_TEST_POSTGRES_URL points at a server, as
scripts/test arranges), and small REST/WebSocket helpers."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import socket
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import httpx
import pytest
from sqlalchemy import select
from websockets.sync.client import ClientConnection, connect

from server.app import create_app
from server.commands import admin as admin_command
from server.commands.serve import make_server
from server.db.engine import make_engine, session_factory
from server.db.models import ExerciseResult
from server.realtime.estimation_link import PipelineFactory, realtime_pipeline
from server.settings import Settings

POSTGRES_URL = os.environ.get("TAISO_TEST_POSTGRES_URL")
BACKENDS = [
    "sqlite",
    pytest.param(
        "postgres",
        marks=pytest.mark.skipif(not POSTGRES_URL, reason="TAISO_TEST_POSTGRES_URL not set (scripts/test sets it)"),
    ),
]
PASSWORD = "correct horse battery"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def fresh_database(backend: str, tmp_dir: str) -> Iterator[str]:
    if backend == "sqlite":
        yield f"sqlite:///{tmp_dir}/taiso.db"
        return
    import psycopg

    assert POSTGRES_URL is not None
    name = f"taiso_test_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(POSTGRES_URL, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    base, _, _ = POSTGRES_URL.rpartition("/")
    try:
        yield f"{base}/{name}"
    finally:
        with psycopg.connect(POSTGRES_URL, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


START_TIMEOUT_S = 180.0


class LiveServer:
    """`taiso serve`'s uvicorn configuration, run on a thread of the test process."""

    def __init__(
        self, settings: Settings, pipeline_factory: PipelineFactory = realtime_pipeline, tls: tuple | None = None
    ):
        self.settings = settings
        # Bound here and handed to uvicorn: a port only looked up (free_port) could be taken by
        # another test's socket before uvicorn binds it.
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        self.port = sock.getsockname()[1]
        self.app = create_app(settings, pipeline_factory)
        self.server = make_server(self.app, settings, "127.0.0.1", self.port, "warning", tls)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]}, daemon=True)
        self.thread.start()
        # The server warms its estimator up before it starts; in a fresh clone that compiles the
        # numba kernels (25 s on an idle machine, measured with an empty NUMBA_CACHE_DIR), longer
        # beside a parallel test run: 30 s was once too short in one.
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.server.started:
            if not self.thread.is_alive():
                raise RuntimeError("the test server stopped while starting (see its log above)")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the test server did not start within {START_TIMEOUT_S:.0f} s")
            time.sleep(0.02)
        secure = "s" if tls else ""
        self.http = f"http{secure}://127.0.0.1:{self.port}"
        self.ws = f"ws{secure}://127.0.0.1:{self.port}"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)


def admin_cli(database_url: str, *args: str) -> int:
    """`taiso admin ARGS` in this process (its own parser: other commands are not involved)."""
    old = os.environ.get("DATABASE_URL")
    os.environ["DATABASE_URL"] = database_url
    os.environ["TAISO_TEST_PASSWORD"] = PASSWORD
    try:
        parser = argparse.ArgumentParser(prog="taiso")
        admin_command.register(parser.add_subparsers(dest="command", required=True))
        parsed = parser.parse_args(["admin", *args])
        return int(parsed.func(parsed))
    finally:
        if old is None:
            os.environ.pop("DATABASE_URL", None)
        else:
            os.environ["DATABASE_URL"] = old


class Api:
    """A logged-in staff member's REST client."""

    def __init__(self, base: str, username: str, password: str = PASSWORD):
        self.client = httpx.Client(base_url=base, timeout=30)
        r = self.client.post("/api/auth/token", data={"username": username, "password": password})
        assert r.status_code == 200, r.text
        self.client.headers["Authorization"] = f"Bearer {r.json()['access_token']}"

    def get(self, path: str, **kw) -> httpx.Response:
        return self.client.get(path, **kw)

    def post(self, path: str, **kw) -> httpx.Response:
        return self.client.post(path, **kw)

    def put(self, path: str, **kw) -> httpx.Response:
        return self.client.put(path, **kw)

    def patch(self, path: str, **kw) -> httpx.Response:
        return self.client.patch(path, **kw)

    def participant(self, name: str, consent: bool = True) -> dict:
        r = self.post("/api/participants", json={"display_name": name, "consent": consent})
        assert r.status_code == 201, r.text
        return r.json()

    def session(self, participant_ids: list[int], template: str = "pose1", seed: int = 0) -> dict:
        r = self.post(
            "/api/sessions",
            json={"game": "exercise", "template": template, "participants": participant_ids, "seed": seed},
        )
        assert r.status_code == 201, r.text
        return r.json()


@dataclass
class Deployment:
    """Centre A (admin `ada`, caregiver `carl`), centre B (admin `bob`), a live server."""

    server: LiveServer
    database_url: str
    ada: Api
    carl: Api
    bob: Api

    def fresh_server(self, pipeline_factory: PipelineFactory = realtime_pipeline, **overrides: object) -> LiveServer:
        """Another server on the same database (e.g. with other settings)."""
        return LiveServer(replace(self.server.settings, **overrides), pipeline_factory)


def deploy(database_url: str, **overrides: object) -> Deployment:
    for args in (
        ("create-centre", "Sunrise Centre"),
        ("create-centre", "Harbour Centre"),
        (
            "create-user",
            "--centre",
            "Sunrise Centre",
            "--username",
            "ada",
            "--role",
            "admin",
            "--password-env",
            "TAISO_TEST_PASSWORD",
        ),
        (
            "create-user",
            "--centre",
            "Sunrise Centre",
            "--username",
            "carl",
            "--role",
            "caregiver",
            "--password-env",
            "TAISO_TEST_PASSWORD",
        ),
        (
            "create-user",
            "--centre",
            "Harbour Centre",
            "--username",
            "bob",
            "--role",
            "admin",
            "--password-env",
            "TAISO_TEST_PASSWORD",
        ),
    ):
        assert admin_cli(database_url, *args) == 0
    settings = Settings(database_url=database_url, grace_s=1.0, snapshot_hz=30.0)
    server = LiveServer(replace(settings, **overrides))
    return Deployment(server, database_url, Api(server.http, "ada"), Api(server.http, "carl"), Api(server.http, "bob"))


@pytest.fixture(scope="module", params=BACKENDS)
def deployment(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    with fresh_database(request.param, str(tmp_path_factory.mktemp("db"))) as url:
        dep = deploy(url)
        try:
            yield dep
        finally:
            dep.server.stop()


# ---- WebSocket helpers ----------------------------------------------------------------------
CAMERA = {"id": "front", "width": 1204, "height": 1204}


def stored_results(dep: Deployment, session_id: int, at_least: int = 0, timeout: float = 20.0) -> list[ExerciseResult]:
    """The session's stored exercise results, waiting (up to `timeout` s) for `at_least` of them:
    the session's writer stores a result just after the room reports it, on its own thread."""
    engine = make_engine(dep.database_url)
    deadline = time.monotonic() + timeout
    try:
        while True:
            with session_factory(engine)() as db:
                rows = list(db.scalars(select(ExerciseResult).where(ExerciseResult.session_id == session_id)))
            if len(rows) >= at_least or time.monotonic() > deadline:
                return rows
            time.sleep(0.05)
    finally:
        engine.dispose()


def ws_connect(server: LiveServer, path: str) -> ClientConnection:
    return connect(server.ws + path, max_size=2**25, open_timeout=10, close_timeout=5, legacy=True)


def send(ws: ClientConnection, msg: dict | str | bytes) -> None:
    ws.send(msg if isinstance(msg, str | bytes) else json.dumps(msg))


def recv(ws: ClientConnection, timeout: float = 10.0) -> dict:
    return json.loads(ws.recv(timeout=timeout))


def recv_until(ws: ClientConnection, kind: str, timeout: float = 20.0) -> dict:
    """Next message of `kind`, skipping others (acks, feedback, prompts)."""
    deadline = time.monotonic() + timeout
    while True:
        msg = recv(ws, max(0.01, deadline - time.monotonic()))
        if msg["type"] == kind:
            return msg


def join(server: LiveServer, code: str, camera: dict | None = None, **extra: object) -> tuple[ClientConnection, dict]:
    ws = ws_connect(server, "/ws/capture")
    send(ws, {"type": "join", "v": 1, "id": "j1", "code": code, "camera": camera or CAMERA, **extra})
    return ws, recv(ws, timeout=30.0)  # a worker-pool server may still be starting its processes


def close_code(ws: ClientConnection, timeout: float = 10.0) -> int | None:
    """Drain until the server closes; the close code it sent (None if it did not close)."""
    from websockets.exceptions import ConnectionClosed

    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ws.recv(timeout=max(0.01, deadline - time.monotonic()))
    except ConnectionClosed as exc:
        return exc.rcvd.code if exc.rcvd else None
    except TimeoutError:
        pass
    return None


# ---- synthetic phones ------------------------------------------------------------------------
def synthetic_stream(
    template: str = "pose1", camera_ids: tuple[str, ...] = ("front",), noise_px: float = 1.0, seed: int = 0
):  # header, frames
    """A T-pose lead-in, the template once (one repetition) and 0.7 s still in its end posture,
    rendered by server.estimation.synthetic."""
    import numpy as np

    from server.estimation import synthetic
    from server.estimation.templates import load_template

    motion = load_template(template).angles
    angles = np.concatenate([synthetic.tpose_lead_in(motion[0]), motion, np.repeat(motion[-1:], 21, axis=0)])
    cams = [synthetic.Camera(id=camera_ids[0])]
    cams += [synthetic.second_view(camera_id=c) for c in camera_ids[1:]]
    rendered = synthetic.render(angles, cams, noise_px=noise_px, seed=seed)
    return synthetic.to_stream([rendered], cams)


def keypoints_message(line, **extra: object) -> dict:  # a FrameLine
    return {
        "type": "keypoints",
        "v": 1,
        "id": f"{line.camera}-{line.frame}",
        **line.model_dump(include={"camera", "t", "frame", "people"}),
        **extra,
    }


class DisplayRecorder:
    """A display on its own thread: keeps every message it receives, in order."""

    def __init__(self, server: LiveServer, session: dict, last_seq: int | None = None):
        self.ws = ws_connect(server, "/ws/display")
        sub = {"type": "subscribe", "v": 1, "session": session["id"], "token": session["display_token"]}
        if last_seq is not None:
            sub["last_seq"] = last_seq
        send(self.ws, sub)
        self.subscribed = recv(self.ws)
        assert self.subscribed["type"] == "subscribed", self.subscribed
        self.messages: list[dict] = []
        self.close_code: int | None = None
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            for raw in self.ws:
                with self._cond:
                    self.messages.append(json.loads(raw))
                    self._cond.notify_all()
        except ConnectionClosed as exc:
            self.close_code = exc.rcvd.code if exc.rcvd else None
        if self.close_code is None and self.ws.protocol.close_rcvd is not None:
            self.close_code = self.ws.protocol.close_rcvd.code
        with self._cond:
            self._cond.notify_all()

    @property
    def snapshots(self) -> list[dict]:
        with self._cond:
            return [m for m in self.messages if m["type"] == "snapshot"]

    def events(self) -> list[dict]:
        return [e for s in self.snapshots for e in s["events"]]

    def wait_for(self, predicate, timeout: float = 30.0) -> dict:
        """The first event for which predicate(event) holds, waiting for it to arrive."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for s in (m for m in self.messages if m["type"] == "snapshot"):
                    for e in s["events"]:
                        if predicate(e):
                            return e
                left = deadline - time.monotonic()
                if left <= 0 or not self._thread.is_alive():
                    raise AssertionError(f"event not seen; last messages {self.messages[-3:]}")
                self._cond.wait(left)

    def wait_snapshot(self, predicate, timeout: float = 30.0) -> dict:
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for m in self.messages:
                    if m["type"] == "snapshot" and predicate(m):
                        return m
                left = deadline - time.monotonic()
                if left <= 0 or not self._thread.is_alive():
                    raise AssertionError(f"snapshot not seen; last {self.messages[-2:]}")
                self._cond.wait(left)

    def close(self) -> None:
        self.ws.close()
        self._thread.join(timeout=10)


@contextlib.contextmanager
def centre_https(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Deployment, LiveServer, Path]]:
    """A deployment with a second server over https with the centre's CA (`taiso serve --centre`),
    and the CA certificate's path, for the tests of a browser or display that trusts it."""
    from server.tls import CA_CERT, centre_certificate

    tls_dir = tmp_path_factory.mktemp("tls")
    tls = centre_certificate(tls_dir, ["localhost", "127.0.0.1"])
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        dep = deploy(url)
        server = LiveServer(replace(dep.server.settings, centre_ca=tls_dir / CA_CERT), tls=tls)
        try:
            yield dep, server, tls_dir / CA_CERT
        finally:
            server.stop()
            dep.server.stop()
