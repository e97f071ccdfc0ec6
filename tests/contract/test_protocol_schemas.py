"""The committed JSON Schemas in docs/protocol/ are the ones the models produce today."""

from __future__ import annotations

import json

import jsonschema

from server.protocol.errors import CloseCode, ErrorCode
from server.protocol.schemas import DOCS_DIR, render


def test_committed_schemas_are_current() -> None:
    stale = [
        name
        for name, text in render().items()
        if not (DOCS_DIR / name).exists() or (DOCS_DIR / name).read_text("utf-8") != text
    ]
    assert not stale, f"run `python -m server.protocol.schemas` and commit: {stale}"


def test_schemas_are_valid_and_reject_what_the_server_rejects() -> None:
    capture = json.loads((DOCS_DIR / "capture-client.schema.json").read_text("utf-8"))
    jsonschema.Draft202012Validator.check_schema(capture)
    validator = jsonschema.Draft202012Validator(capture)
    join = {"type": "join", "v": 1, "code": "123456", "camera": {"id": "front", "width": 640, "height": 480}}
    assert validator.is_valid(join)
    assert not validator.is_valid({**join, "code": "12345"})
    assert not validator.is_valid({**join, "v": 2})
    assert not validator.is_valid({**join, "surprise": True})


def test_every_error_and_close_code_is_documented() -> None:
    doc = (DOCS_DIR.parent / "protocol.md").read_text("utf-8")
    missing = [c.value for c in ErrorCode if f"`{c.value}`" not in doc]
    missing += [str(c.value) for c in CloseCode if f"| {c.value} |" not in doc]
    assert not missing, f"document these in docs/protocol.md: {missing}"
