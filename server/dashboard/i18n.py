"""The dashboard's own catalogue (English and Japanese), the language choice, and the server's
error codes in the reader's language.

The language comes from the `lang` cookie (set by the switch on every page) or else from the
browser's Accept-Language; English is the fallback for a missing key.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import cache
from importlib import resources

from fastapi import Request

from server.i18n import LANGUAGES, negotiate

COOKIE = "taiso_lang"


@cache
def catalogue(lang: str) -> dict[str, str]:
    return json.loads((resources.files("server.dashboard") / f"{lang}.json").read_text("utf-8"))


def language(request: Request) -> str:
    chosen = request.cookies.get(COOKIE)
    return chosen if chosen in LANGUAGES else negotiate(request.headers.get("accept-language"))


def translator(lang: str) -> Callable[..., str]:
    """t(key, **fields): the sentence for key in lang (English if missing, else the key)."""
    own, fallback = catalogue(lang), catalogue("en")

    def t(key: str, **fields: object) -> str:
        template = own.get(key) or fallback.get(key) or key
        try:
            return template.format(**fields)
        except (KeyError, IndexError, ValueError):
            return template

    return t


def error_text(t: Callable[..., str], code: str) -> str:
    """A REST error code as a sentence (the API's English message is for logs)."""
    key = f"error.{code}"
    text = t(key)
    return t("error.unexpected") if text == key else text
