"""Every key a client can show has an English and a Japanese text (issue 18: POSE_UNKNOWN was
empty, so the big screen showed the raw key). One check over each client's catalogue — the
server's (server/i18n), the phone page's locales, the Godot display's texts.csv and the
dashboard's — plus the keys the clients build from values the server sends (pose names, games,
exercise templates), which no literal-key check can see."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from server.estimation.poses import POSE_NAMES
from server.estimation.templates import list_templates, load_template
from server.games.registry import ROOMS

ROOT = Path(__file__).resolve().parents[2]


def _flat(data: dict, prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def _json_pair(folder: str) -> dict[str, dict[str, str]]:
    return {lang: _flat(json.loads((ROOT / folder / f"{lang}.json").read_text("utf-8"))) for lang in ("en", "ja")}


def _godot() -> dict[str, dict[str, str]]:
    with (ROOT / "clients/godot/i18n/texts.csv").open(encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    return {
        lang: {r[0]: (r[header.index(lang)] if len(r) > header.index(lang) else "") for r in rows[1:] if r}
        for lang in ("en", "ja")
    }


CATALOGUES = {
    "server": lambda: _json_pair("server/i18n"),
    "phone page": lambda: _json_pair("clients/phone_capture/src/locales"),
    "godot display": _godot,
    "dashboard": lambda: _json_pair("server/dashboard"),
}


@pytest.mark.parametrize("client", list(CATALOGUES))
def test_every_key_has_a_text_in_both_languages(client: str) -> None:
    texts = CATALOGUES[client]()
    assert set(texts["en"]) == set(texts["ja"]), set(texts["en"]) ^ set(texts["ja"])
    empty = [f"{lang}:{key}" for lang, table in texts.items() for key, text in table.items() if not str(text).strip()]
    assert not empty, empty


def test_keys_built_from_what_the_server_sends() -> None:
    godot = _godot()
    for pose in (*POSE_NAMES, "unknown"):  # poses.classify returns a name or "unknown"
        key = f"POSE_{pose.upper()}"
        assert godot["en"].get(key, "").strip() and godot["ja"].get(key, "").strip(), key
    dashboard = _json_pair("server/dashboard")
    for game in ("exercise", *ROOMS):
        assert dashboard["en"].get(f"game.{game}") and dashboard["ja"].get(f"game.{game}"), game
    for status in ("open", "ended"):
        assert dashboard["ja"].get(f"sessions.status.{status}"), status
    for name in list_templates():  # the dashboard shows a template's own title (context.template_titles)
        title = load_template(name).title
        assert title.get("en", "").strip() and title.get("ja", "").strip(), name
