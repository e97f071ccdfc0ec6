"""The staff password policy: at least 8 characters (StaffIn) and none of the common passwords in
common_passwords.txt, which guessers try first (NIST SP 800-63B asks for exactly this blocklist,
not for character classes)."""

from __future__ import annotations

from functools import cache
from importlib import resources


@cache
def common_passwords() -> frozenset[str]:
    text = (resources.files("server.api") / "common_passwords.txt").read_text("utf-8")
    return frozenset(line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#"))


def acceptable_password(password: str) -> str:
    """The password, or ValueError (its text is never part of the message)."""
    if password.strip().lower() in common_passwords():
        raise ValueError("is one of the most common passwords; please choose another")
    return password
