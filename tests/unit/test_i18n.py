"""The translation layer: complete catalogues, fallbacks, language negotiation."""

import re

from server.i18n import LANGUAGES, catalogue, negotiate, translate


def fields(text: str) -> set[str]:
    return set(re.findall(r"{(\w+)}", text))


def test_every_language_has_every_message_with_the_same_fields():
    english = catalogue("en")
    for lang in LANGUAGES:
        cat = catalogue(lang)
        assert set(cat) == set(english), lang
        for code, text in cat.items():
            assert text.strip() and fields(text) == fields(english[code]), (lang, code)


def test_translate_fills_fields_and_falls_back():
    assert translate("calibration.progress", "ja", percent=40).endswith("40%")
    assert translate("calibration.progress", "fr", percent=40) == translate("calibration.progress", "en", percent=40)
    assert translate("no.such.code", "ja") == "no.such.code"
    assert "{percent}" in translate("calibration.progress", "en")  # a missing field never raises


def test_language_negotiation():
    assert negotiate("ja-JP,ja;q=0.9,en;q=0.8") == "ja"
    assert negotiate("fr-FR,en;q=0.5,ja;q=0.7") == "ja"
    assert negotiate("de") == "en" and negotiate(None) == "en" and negotiate("ja;q=bad,en") == "en"


def test_every_protocol_error_has_a_sentence_in_every_language():
    from server.protocol.errors import ErrorCode, message_for

    for code in ErrorCode:
        for lang in LANGUAGES:
            assert f"error.{code.value}" in catalogue(lang), (lang, code)
        assert message_for(code, "ja") != message_for(code, "en")
