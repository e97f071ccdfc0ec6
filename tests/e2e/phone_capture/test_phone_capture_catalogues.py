"""The phone page's translation catalogues: English and Japanese have the same sentences, and
every key the page names literally (t("…"), data-i18n="…") is in them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e
SRC = Path(__file__).resolve().parents[3] / "clients" / "phone_capture" / "src"


def flat(node: dict, prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for key, value in node.items():
        if isinstance(value, dict):
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def test_catalogues_match_and_cover_the_page() -> None:
    en, ja = (flat(json.loads((SRC / "locales" / f"{lang}.json").read_text("utf-8"))) for lang in ("en", "ja"))
    assert en.keys() == ja.keys()
    assert all(isinstance(v, str) and v.strip() for v in [*en.values(), *ja.values()])
    assert all(set(re.findall(r"\{(\w+)\}", en[k])) == set(re.findall(r"\{(\w+)\}", ja[k])) for k in en)
    used = set(re.findall(r'data-i18n="([\w.]+)"', (SRC / "index.html").read_text("utf-8")))
    for script in SRC.glob("*.js"):
        used |= set(re.findall(r'\bt\("([\w.]+)"', script.read_text("utf-8")))
    assert used and used <= en.keys(), sorted(used - en.keys())
