"""`taiso --help` and every subcommand's `--help` load no heavy dependency: each subcommand
imports what it needs when it runs (start-up figures: bench/cli_startup.py)."""

from __future__ import annotations

import json
import subprocess
import sys

from server.cli import COMMANDS
from server.commands.template_names import template_names
from server.estimation.templates import list_templates

HEAVY = ("numpy", "scipy", "cv2", "numba", "onnxruntime", "fastapi", "uvicorn", "sqlalchemy", "pydantic",
         "asyncio", "server.estimation.multiview", "server.app")  # fmt: skip
PROBE = """
import contextlib, io, json, sys
import server.cli
names = [m.removeprefix("server.commands.") for m in server.cli.COMMANDS]
names = ["import" if n == "import_cmd" else n for n in names]
for argv in [["--help"]] + [[n, "--help"] for n in names]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        server.cli.main(argv)
print(json.dumps(sorted(sys.modules)))
"""


def test_help_of_every_command_imports_no_heavy_dependency():
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, check=True)
    loaded = json.loads(done.stdout)
    heavy = sorted(m for m in loaded if any(m == h or m.startswith(h + ".") for h in HEAVY))
    assert heavy == [], f"--help imported {heavy[:8]}"
    assert "server.commands.estimate" in loaded and len(COMMANDS) >= 10  # every command was asked


def test_template_names_for_the_cli_are_the_templates():
    assert template_names() == sorted(list_templates())
