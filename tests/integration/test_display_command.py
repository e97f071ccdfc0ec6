"""`taiso display` assembles the Godot display's options for a centre's PC: the server as ws(s)://,
the centre's CA (local, or fetched from the server once and kept), full screen, pairing unless a
session is given; and says so plainly when Godot is missing."""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import pytest

from integration.serverkit import LiveServer, fresh_database
from server.commands import display
from server.settings import Settings
from server.tls import CA_CERT, centre_certificate, fingerprint


def taiso_display(*args: str) -> int:
    parser = argparse.ArgumentParser(prog="taiso")
    display.register(parser.add_subparsers(dest="command", required=True))
    parsed = parser.parse_args(["display", *args])
    return int(parsed.func(parsed))


@pytest.fixture(scope="module")
def https_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveServer, Path]]:
    tls_dir = tmp_path_factory.mktemp("tls")
    tls = centre_certificate(tls_dir, ["localhost", "127.0.0.1"])
    with fresh_database("sqlite", str(tmp_path_factory.mktemp("db"))) as url:
        server = LiveServer(replace(Settings(database_url=url), centre_ca=tls_dir / CA_CERT), tls=tls)
        try:
            yield server, tls_dir / CA_CERT
        finally:
            server.stop()


def test_another_pc_fetches_the_ca_once_and_starts_a_kiosk(https_server, tmp_path, monkeypatch, capsys) -> None:
    server, ca = https_server
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    address = server.http  # https://127.0.0.1:PORT, as staff type it
    assert taiso_display("--server", address, "--godot", "/usr/bin/godot", "--dry-run") == 0
    out, err = capsys.readouterr()
    command = shlex.split(out)
    kept = tmp_path / "config" / "taiso" / CA_CERT
    assert kept.read_bytes() == ca.read_bytes() and fingerprint(ca) in err
    assert command[:4] == ["/usr/bin/godot", "--path", str(display.PROJECT), "--fullscreen"]
    assert command[4:] == ["--", f"--server={server.ws}", f"--ca={kept}"]
    assert not any(a.startswith("--session") for a in command)  # pairs itself
    assert taiso_display("--server", address, "--godot", "godot", "--dry-run", "--lang", "ja", "--windowed") == 0
    again = shlex.split(capsys.readouterr().out)
    assert "--fullscreen" not in again and "--lang=ja" in again and f"--ca={kept}" in again


def test_on_the_server_machine_it_uses_the_local_ca(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    centre_certificate(tmp_path / "taiso-tls", ["localhost"])
    assert taiso_display("--godot", "godot", "--dry-run", "--session", "12", "--token", "T") == 0
    command = shlex.split(capsys.readouterr().out)
    assert command[-4:] == [
        "--server=wss://localhost:8000",
        f"--ca={tmp_path / 'taiso-tls' / CA_CERT}",
        "--session=12",
        "--token=T",
    ]


def test_plain_http_and_missing_godot(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert taiso_display("--server", "192.168.1.20:8000", "--godot", "godot", "--dry-run") == 0
    assert shlex.split(capsys.readouterr().out)[-1] == "--server=ws://192.168.1.20:8000"
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("TAISO_GODOT", raising=False)
    assert taiso_display("--dry-run") == 1
    assert "Godot 4 is not installed" in capsys.readouterr().err


def test_an_unreachable_server_is_a_clear_error(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert taiso_display("--server", "https://127.0.0.1:9", "--godot", "godot", "--dry-run") == 1
    assert "cannot get the centre's certificate" in capsys.readouterr().err
