"""The big screen's counted texts in real Godot: "1 point" singular, "2 points" plural (issue 18
showed "1 points"), one form in Japanese."""

from __future__ import annotations

import subprocess

import pytest

from e2e.godotkit import SCRIPT, require_godot


@pytest.mark.parametrize(
    ("lang", "expected"), [("en", ["0 points", "1 point", "2 points"]), ("ja", ["0 点", "1 点", "2 点"])]
)
def test_points_are_singular_for_one(lang: str, expected: list[str]) -> None:
    require_godot()
    proc = subprocess.run(
        [
            str(SCRIPT),
            "run",
            "--headless",
            "--path",
            "/project",
            "-s",
            "res://tests/texts_dump.gd",
            "--",
            lang,
            "0",
            "1",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert [line[5:] for line in proc.stdout.splitlines() if line.startswith("TEXT:")] == expected
