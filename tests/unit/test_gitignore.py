"""Files `taiso serve` writes into the checkout that must never be committed: the TLS keys
(`./taiso-tls`, the centre CA's private key among them) and SQLite's write-ahead side files."""

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "path",
    [
        "taiso-tls/centre-ca-key.pem",
        "taiso-tls/server-key.pem",
        "taiso.db",
        "taiso.db-wal",
        "taiso.db-shm",
        "data/other.db-wal",
    ],
)
def test_server_files_are_ignored_by_git(path: str) -> None:
    if not shutil.which("git") or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    assert subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT).returncode == 0, path
