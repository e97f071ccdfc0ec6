"""docs/centre-guide.md walked through as a new staff member would, with the real parts: `taiso
serve --centre` (its own CA, https on every address), `taiso admin` for the first account, the
dashboard in headless Chromium that trusts the centre's CA (an NSS database, as a tablet that
installed it from the "Phones and tablets" page), the Godot big screen as a kiosk over wss://
paired by its code, two phones (`taiso replay` of a recorded stream over wss://), and the end of
the session with its summary. No command line is edited between the steps."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from integration.serverkit import PASSWORD, free_port

from e2e.dashboard_browser import shot, tablet, with_chromium
from e2e.godotkit import ROOT, Display, require_godot
from e2e.test_centre_https import trusting_home
from server.tls import CA_CERT

pytestmark = pytest.mark.e2e
STREAM = ROOT / "tests" / "data" / "streams" / "pose2_forward.jsonl"


def taiso(cwd: Path, env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "server.cli", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )


def test_a_new_staff_member_runs_a_two_player_session_from_the_guide(tmp_path: Path) -> None:
    require_godot()
    centre = tmp_path / "centre"  # the checkout's folder on the centre's PC
    centre.mkdir()
    env = {
        **os.environ,
        "DATABASE_URL": f"sqlite:///{centre}/taiso.db",
        "PYTHONPATH": str(ROOT),
        "TAISO_ESTIMATION_PROCESSES": "0",
        "TAISO_STAFF_PASSWORD": PASSWORD,
    }
    # step 2: the centre and the first account
    assert taiso(centre, env, "admin", "create-centre", "Sunrise Centre").returncode == 0
    assert (
        taiso(
            centre,
            env,
            "admin",
            "create-user",
            "--centre",
            "Sunrise Centre",
            "--username",
            "ada",
            "--role",
            "admin",
            "--password-env",
            "TAISO_STAFF_PASSWORD",
        ).returncode
        == 0
    )
    # step 3: scripts/serve --centre
    port = free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--centre", "--port", str(port)],
        cwd=centre,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    ca = centre / "taiso-tls" / CA_CERT
    base = f"https://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while (
            not ca.is_file()
            or subprocess.run(["curl", "-sf", "--cacert", str(ca), f"{base}/healthz"], capture_output=True).returncode
            != 0
        ):
            assert server.poll() is None and time.monotonic() < deadline, "the server did not start"
            time.sleep(0.5)
        # step 4: the big screen, with the CA as `taiso display` passes it
        (tmp_path / "display").mkdir()
        (tmp_path / "display" / CA_CERT).write_bytes(ca.read_bytes())
        display = Display(
            tmp_path / "display",
            f"--server=wss://127.0.0.1:{port}",
            f"--ca=/out/{CA_CERT}",
            "--exit-on=results",
            "--timeout=300",
            "--lang=en",
            screenshots=False,
        )
        phones_env = {**env, "SSL_CERT_FILE": str(ca)}  # phones that installed the CA (step 6)

        def staff(browser) -> dict:  # steps 5-11 on the tablet
            page = tablet(browser)
            page.goto(f"{base}/")  # the address the server printed
            page.fill("#username", "ada")
            page.fill("#password", PASSWORD)
            page.click("button[type=submit]")
            assert page.locator("#first-steps").count() == 1
            page.click("#first-steps a[href$='/manage/participants']")  # step 7
            for name in ("Hana", "Kenji"):
                page.fill("#display_name", name)
                page.check("#consent")
                page.click("#add-participant")
            page.click("nav a[href$='/sessions']")  # step 8
            page.click("#new-session")
            page.select_option("#game", "exercise")
            page.select_option("#template", "pose2")
            for name in ("Hana", "Kenji"):
                page.get_by_label(name).check()
            page.click("#start-session")
            page.wait_for_selector(".join-code")
            code = ""
            deadline = time.monotonic() + 60
            while len(code) != 6:  # step 9: the code on the big screen
                assert time.monotonic() < deadline, display.record
                code = display.record.get("pairing_code") or ""
                time.sleep(0.2)
            page.fill("#pairing-code", f"{code[:3]} {code[3:]}")
            page.click("form.pair button")
            page.wait_for_selector(".display-here")
            shot(page, "session-big-screen")
            display.wait_screen("lobby")
            codes = [el.get_attribute("data-code") for el in page.query_selector_all(".join-code")]
            phones = [
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "server.cli",
                        "replay",
                        str(STREAM),
                        "--url",
                        f"wss://127.0.0.1:{port}/ws/capture",
                        "--code",
                        c,
                        "--speed",
                        "0.5",
                    ],
                    cwd=ROOT,
                    env=phones_env,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT,
                    text=True,
                )
                for c in codes
            ]  # step 10 (half speed: one estimation thread on a shared machine)
            outputs = [p.communicate(timeout=180)[0] for p in phones]
            assert [p.returncode for p in phones] == [0, 0], outputs
            display.wait_screen("lobby", times=2, timeout_s=60)  # both have left: every result stored
            page.reload()
            page.click("#end-session")  # step 11
            page.wait_for_selector("#session-summary")
            shot(page, "session-summary")
            return {
                "counts": [int(c) for c in page.locator("#session-summary .count").all_inner_texts()],
                "names": page.locator("#session-summary td:first-child").all_inner_texts(),
                "phones": [o[-300:] for o in outputs],
            }

        seen = with_chromium(staff, env=trusting_home(tmp_path / "home", ca))
        status, record = display.wait(timeout_s=120)
    finally:
        server.terminate()
        out = server.communicate(timeout=60)[0]
    assert "Open the dashboard at https://" in out and "0.0.0.0" not in out.split("Open the dashboard")[1][:80]
    assert seen["names"] == ["Hana", "Kenji"], seen
    assert all(n >= 1 for n in seen["counts"]), (seen, record.get("results"))
    assert status == 0 and not display.errors(), (record, display.errors())
    screens = record["screens"]
    assert screens[0] == "pairing" and "exercise" in screens and screens[-1] == "results", screens
    assert record["connection"][:2] == ["connecting", "live"] and record["connection"][-1] == "ended"
    assert set(record["players"].values()) == {"Hana", "Kenji"}
