"""Export the protocol's JSON Schemas to docs/protocol/ (`python -m server.protocol.schemas`).

The committed files are checked against the models by tests/contract/test_protocol_schemas.py;
after changing a message model, run this module and commit the result.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter

from server.protocol.messages import (
    CaptureMessage,
    DisplayMessage,
    FrameHeader,
    ServerMessage,
)
from server.protocol.stream import FrameLine, StreamHeader

DOCS_DIR = Path(__file__).resolve().parents[2] / "docs" / "protocol"
SCHEMAS: dict[str, Any] = {  # models and unions of models (TypeAdapter takes either)
    "capture-client.schema.json": CaptureMessage,
    "display-client.schema.json": DisplayMessage,
    "server.schema.json": ServerMessage,
    "frame-header.schema.json": FrameHeader,
    "stream-header.schema.json": StreamHeader,
    "stream-frame.schema.json": FrameLine,
}


def render() -> dict[str, str]:
    """File name -> schema text (stable: sorted keys, trailing newline)."""
    out = {}
    for name, model in SCHEMAS.items():
        schema = TypeAdapter(model).json_schema(mode="serialization")
        schema = {
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": f"https://taiso.invalid/protocol/v1/{name}",
            **schema,
        }
        out[name] = json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    return out


def export(directory: Path = DOCS_DIR) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in render().items():
        path = directory / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


if __name__ == "__main__":
    for path in export(Path(sys.argv[1]) if len(sys.argv) > 1 else DOCS_DIR):
        print(path)
