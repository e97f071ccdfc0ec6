"""GDScript lint and format checks of the display client (gdtoolkit 4, settings in
clients/godot/gdlintrc), and its translation catalogue: every key a script asks for is there, in
English and Japanese."""

from __future__ import annotations

import csv
import re
import subprocess
import sys
from pathlib import Path

from e2e.godotkit import ROOT

PROJECT = ROOT / "clients" / "godot"
BIN = Path(sys.executable).parent
SCRIPTS = sorted(PROJECT.rglob("*.gd"))


def test_gdscript_passes_gdlint() -> None:
    proc = subprocess.run([str(BIN / "gdlint"), *map(str, SCRIPTS)], cwd=PROJECT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_gdscript_is_formatted() -> None:
    proc = subprocess.run(
        [str(BIN / "gdformat"), "--check", "--line-length", "120", *map(str, SCRIPTS)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_text_a_viewer_reads_is_in_english_and_japanese() -> None:
    with open(PROJECT / "i18n" / "texts.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["keys", "en", "ja"]
    catalogue = {row[0]: row[1:] for row in rows[1:]}
    wanted = set()
    for script in SCRIPTS:
        source = script.read_text()
        wanted |= set(re.findall(r'tr\("([A-Z0-9_]+)"\)', source))
        wanted |= set(re.findall(r'"((?:MSG|PRAISE)_[A-Z_]+)"', source))
    wanted |= {f"POSE_{pose.upper()}" for pose in ("left_up", "right_up", "arms_side", "arms_up", "arms_forward")}
    assert wanted and wanted <= set(catalogue), sorted(wanted - set(catalogue))
    for key in wanted:
        en, ja = catalogue[key]
        assert en and ja, key
        assert en.count("%") == ja.count("%"), key  # the same placeholders in both
