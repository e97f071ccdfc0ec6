"""The server's translation layer: every sentence a player, caregiver or staff member reads.

Messages are keyed by stable codes (error codes, pipeline problems, prompts) in one JSON catalogue
per language (`en.json`, `ja.json` beside this file). English is the fallback; `{name}` fields
are filled from keyword arguments. The phone page, the display and the dashboard have their own
catalogues for their own texts and use these codes for what the server says.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources

LANGUAGES = ("en", "ja")
DEFAULT = "en"


@cache
def catalogue(lang: str) -> dict[str, str]:
    text = (resources.files("server.i18n") / f"{lang}.json").read_text(encoding="utf-8")
    return json.loads(text)


def translate(code: str, lang: str = DEFAULT, **fields: object) -> str:
    """The sentence for `code` in `lang` (falling back to English, then to the code itself)."""
    lang = lang if lang in LANGUAGES else DEFAULT
    template = catalogue(lang).get(code) or catalogue(DEFAULT).get(code) or code
    try:
        return template.format(**fields)
    except (KeyError, IndexError, ValueError):
        return template


def negotiate(accept_language: str | None) -> str:
    """The best supported language for an HTTP Accept-Language header (or a bare code)."""
    if not accept_language:
        return DEFAULT
    ranked = []
    for i, part in enumerate(accept_language.split(",")):
        tag, _, q = part.strip().partition(";q=")
        try:
            weight = float(q) if q else 1.0
        except ValueError:
            weight = 0.0
        ranked.append((-weight, i, tag.strip().lower().split("-")[0]))
    for _, _, tag in sorted(ranked):
        if tag in LANGUAGES:
            return tag
    return DEFAULT
