"""`taiso serve` as a real process on the embedded SQLite default, its refusal of an unreachable
database, migrations matching the models, and the Docker files (validated: no Docker engine)."""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from ruamel.yaml import YAML

from integration.serverkit import free_port, fresh_database
from server.commands import serve
from server.db.engine import make_engine, migrate
from server.db.models import Base

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def test_serve_creates_and_migrates_the_default_sqlite_file(tmp_path: Path) -> None:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k != "DATABASE_URL"}
    proc = subprocess.Popen(
        [str(BIN / "taiso"), "serve", "--port", str(port), "--log-level", "warning"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                assert httpx.get(f"http://127.0.0.1:{port}/healthz").json() == {"status": "ok", "database": "ok"}
                break
            except httpx.TransportError:
                assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
                assert time.monotonic() < deadline, "taiso serve did not come up"
                time.sleep(0.2)
        assert (tmp_path / "taiso.db").exists()
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        output = proc.stdout.read() if proc.stdout else ""
        assert "Traceback" not in output, output


def test_serve_refuses_an_unreachable_database(monkeypatch, capsys) -> None:
    monkeypatch.setenv("DATABASE_URL", f"postgresql://taiso@127.0.0.1:{free_port()}/none")
    args = argparse.Namespace(host="127.0.0.1", port=free_port(), record=None, log_level="warning", wait_for_db=1.0)
    assert serve.run(args) == 1
    assert "cannot reach the database" in capsys.readouterr().err


def test_migrations_match_the_models(tmp_path: Path) -> None:
    for backend in ("sqlite", "postgres"):
        if backend == "postgres" and not os.environ.get("TAISO_TEST_POSTGRES_URL"):
            continue
        with fresh_database(backend, str(tmp_path)) as url:
            migrate(url)
            engine = make_engine(url)
            with engine.connect() as conn:
                diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
            engine.dispose()
            assert diff == [], f"{backend}: models and migrations differ: {diff}"


def test_compose_file_is_valid_and_wires_server_to_postgres() -> None:
    check = subprocess.run(
        [str(BIN / "check-jsonschema"), "--builtin-schema", "vendor.compose-spec", str(ROOT / "docker-compose.yml")],
        capture_output=True,
        text=True,
    )
    assert check.returncode == 0, check.stdout + check.stderr
    compose = YAML(typ="safe").load((ROOT / "docker-compose.yml").read_text())
    db, server = compose["services"]["db"], compose["services"]["server"]
    assert "pg_isready" in " ".join(db["healthcheck"]["test"])
    assert any(v.startswith("pgdata:") for v in db["volumes"]) and "pgdata" in compose["volumes"]
    assert server["depends_on"]["db"]["condition"] == "service_healthy"
    assert re.match(r"postgresql://taiso:.*@db:5432/taiso$", server["environment"]["DATABASE_URL"])
    assert server["command"][:2] == [".venv/bin/taiso", "serve"] and "--wait-for-db" in server["command"]


def test_dockerfile_builds_with_the_setup_script() -> None:
    lines = [
        ln.strip() for ln in (ROOT / "Dockerfile").read_text().splitlines() if ln.strip() and not ln.startswith("#")
    ]
    runs = [ln[4:] for ln in lines if ln.startswith("RUN ")]
    assert runs == ["scripts/setup"]  # the README's set-up step, nothing else
    assert (ROOT / "scripts" / "setup").exists()
    assert any(ln.startswith("CMD ") and '"serve"' in ln for ln in lines)
    readme = ROOT / "README.md"
    if readme.exists():
        assert "scripts/setup" in readme.read_text()
