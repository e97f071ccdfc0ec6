"""JSON for what the CLI writes: strict (RFC 8259), so that any parser reads it. Python's json
writes NaN and Infinity as bare tokens that strict parsers reject; here they become null
("unknown"), and anything else that is not JSON is an error, never a silent token."""

from __future__ import annotations

import json
import math


def finite_or_null(value: object) -> object:
    """`value` with every non-finite float (also inside lists, tuples and dicts) made None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_null(v) for v in value]
    return value


def dumps(value: object) -> str:
    """One compact line of strict JSON."""
    return json.dumps(finite_or_null(value), separators=(",", ":"), allow_nan=False)
