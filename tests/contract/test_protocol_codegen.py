"""The clients' generated protocol constants are current, and the clients use them instead of
repeating close codes and the protocol version by hand."""

from __future__ import annotations

import re

from server.protocol.codegen import ROOT, constants, outputs
from server.protocol.errors import CloseCode, ErrorCode
from server.protocol.messages import PROTOCOL_VERSION

CLIENTS = [
    ROOT / p
    for p in (
        "clients/phone_capture/src/link.js",
        "clients/phone_capture/src/sender.js",
        "clients/phone_capture/src/capture_session.js",
        "server/dashboard/static/live.js",
        "clients/godot/scripts/connection.gd",
    )
]
# A protocol version written out (`v: 1`, `"v": 1`), or a close code as a number on a line about
# closing (4000 may be milliseconds elsewhere).
_VERSION = re.compile(r"""["']?\bv["']?\s*:\s*\d|PROTOCOL\w*\s*:?=\s*\d""")
_CLOSE = re.compile(r"(?i)(close|code).*\b(" + "|".join(str(c.value) for c in CloseCode) + r")\b")


def test_generated_files_are_current() -> None:
    stale = [
        str(path.relative_to(ROOT))
        for path, text in outputs().items()
        if not path.exists() or path.read_text("utf-8") != text
    ]
    assert not stale, f"run `python -m server.protocol.codegen` and commit: {stale}"


def test_constants_are_the_protocols() -> None:
    version, errors, closes = constants()
    assert version == PROTOCOL_VERSION
    assert sorted(errors.values()) == sorted(c.value for c in ErrorCode)
    assert closes == {c.name: c.value for c in CloseCode}
    files = outputs()
    js, gd = files[ROOT / "clients/phone_capture/src/protocol.js"], files[ROOT / "clients/godot/scripts/protocol.gd"]
    assert f"export const PROTOCOL_VERSION = {PROTOCOL_VERSION};" in js and "  SESSION_ENDED: 4011," in js
    assert f"const PROTOCOL_VERSION := {PROTOCOL_VERSION}" in gd and "const CLOSE_SESSION_ENDED := 4011" in gd


def _code(text: str, comment: str = "//") -> str:
    """The text without line comments (`//` in JS, `#` in GDScript), so that prose may name a code."""
    start = re.compile(rf"(^|\s){comment}")
    return "\n".join(start.split(line, maxsplit=1)[0] for line in text.splitlines())


def test_clients_use_the_generated_constants() -> None:
    literal = []
    for path in CLIENTS:
        comment = "#" if path.suffix == ".gd" else "//"
        for number, line in enumerate(_code(path.read_text("utf-8"), comment).splitlines(), 1):
            if _VERSION.search(line) or _CLOSE.search(line):
                literal.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not literal, "use the generated protocol constants:\n" + "\n".join(literal)


def test_the_literal_check_catches_literals() -> None:
    for line in (
        'ws.send({ type: "leave", v: 1 })',
        'var m := {"type": "subscribe", "v": 1}',
        "if (e.code === 4011) return;",
        "ws.close(1000)",
        "const FINAL_CLOSES = new Set([1000, 4000]);",
        "_socket.close(1000, 'protocol version')",
        "const PROTOCOL = 1;",
        "const PROTOCOL_VERSION := 1",
    ):
        code = _code(line)
        assert _VERSION.search(code) or _CLOSE.search(code), line
    assert not _CLOSE.search("const ACK_TIMEOUT_MS = 4000;")
    assert not _CLOSE.search(_code("x = 1  # closes with 4011", "#"))
    assert not _CLOSE.search(_code("go(); // closes with 4011"))
