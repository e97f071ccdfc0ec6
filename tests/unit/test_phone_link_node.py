"""The phone page's own JavaScript tests (clients/phone_capture/test, node's test runner): the
capture link reports and drops a malformed server message instead of throwing out of its handler."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

PAGE = Path(__file__).resolve().parents[2] / "clients" / "phone_capture"


def test_phone_page_node_tests_pass() -> None:
    node = shutil.which("node")
    assert node, "node is missing: scripts/setup installs it (it builds the phone page)"
    run = subprocess.run([node, "--test", "test/"], cwd=PAGE, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    passed = re.search(r"^# pass (\d+)$", run.stdout, re.M)
    assert passed and int(passed.group(1)) >= 3 and "# fail 0" in run.stdout, run.stdout[-2000:]
