"""`Settings.from_env`: the TAISO_* variables (pydantic-settings), their defaults, and a clear error
naming the variable for a value that does not parse; docs/server.md lists exactly the variables read."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from server.settings import NOT_FROM_ENV, Settings, SettingsError, default_estimation_processes, variable

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def env(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    for f in dataclasses.fields(Settings):
        monkeypatch.delenv(variable(f.name), raising=False)
    return monkeypatch


def test_defaults_without_variables(env: pytest.MonkeyPatch) -> None:
    assert Settings.from_env() == Settings(estimation_processes=default_estimation_processes())


def test_variables_are_read_and_converted(env: pytest.MonkeyPatch) -> None:
    env.setenv("DATABASE_URL", "postgresql://taiso@db/taiso")
    env.setenv("TAISO_GRACE_S", "12.5")
    env.setenv("TAISO_WS_PER_ADDRESS", "9")
    env.setenv("TAISO_RECORD_DIR", "/var/taiso/streams")
    env.setenv("TAISO_ALLOWED_ORIGINS", " https://Taiso.example.org/ ,http://b.local,")
    env.setenv("TAISO_TRUSTED_PROXIES", " 10.0.0.1 ")
    env.setenv("TAISO_API_DOCS", "on")
    env.setenv("TAISO_ESTIMATION_PROCESSES", "0")
    env.setenv("TAISO_TIME_ZONE", "Asia/Tokyo")
    env.setenv("TAISO_SNAPSHOT_HZ", "")  # empty: unset, the default
    s = Settings.from_env(seed=7)
    assert (s.database_url, s.grace_s, s.ws_per_address, s.seed) == ("postgresql://taiso@db/taiso", 12.5, 9, 7)
    assert s.record_dir == Path("/var/taiso/streams")
    assert s.allowed_origins == ("https://taiso.example.org", "http://b.local")
    assert (s.trusted_proxies, s.api_docs, s.estimation_processes) == ("10.0.0.1", True, 0)
    assert (s.time_zone, s.snapshot_hz) == ("Asia/Tokyo", 60.0)


def test_the_centre_ca_is_not_read_from_the_environment(env: pytest.MonkeyPatch) -> None:
    env.setenv("TAISO_CENTRE_CA", "/etc/ssl/ca.pem")
    assert Settings.from_env().centre_ca is None


@pytest.mark.parametrize(
    ("name", "value"),
    [("TAISO_SNAPSHOT_HZ", "fast"), ("TAISO_EVENT_BUFFER", "2.5"), ("TAISO_API_DOCS", "maybe"), ("TAISO_SEED", "0x10")],
)
def test_a_bad_value_names_its_variable(env: pytest.MonkeyPatch, name: str, value: str) -> None:
    env.setenv(name, value)
    with pytest.raises(SettingsError, match=f"^{name}='{re.escape(value)}': "):
        Settings.from_env()


def test_taiso_serve_reports_a_bad_variable_without_a_traceback(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "server.cli", "serve", "--port", "0"],
        cwd=ROOT,
        env={"PATH": "/usr/bin:/bin", "TAISO_GRACE_S": "soon", "DATABASE_URL": f"sqlite:///{tmp_path}/t.db"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2, run.stderr
    assert run.stderr.startswith("error: TAISO_GRACE_S='soon': "), run.stderr
    assert "Traceback" not in run.stderr


def test_docs_list_exactly_the_variables_read() -> None:
    """docs/server.md's settings table names every variable `from_env` reads, and no other."""
    text = (ROOT / "docs" / "server.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `((?:TAISO_|DATABASE_URL)[A-Z_]*)` \|", text, flags=re.M))
    read = {variable(f.name) for f in dataclasses.fields(Settings) if f.name not in NOT_FROM_ENV}
    assert documented == read
