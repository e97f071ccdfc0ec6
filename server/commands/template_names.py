"""The exercise templates' names for the CLI's `choices`, from the template files' names: listing
them must not load the templates (numpy) when all the user asked for is `taiso --help`."""

from __future__ import annotations

from functools import cache
from importlib import resources


@cache
def template_names() -> list[str]:
    """Names of the shipped templates (`server/estimation/templates/NAME.json`), sorted."""
    folder = resources.files("server.estimation") / "templates"
    return sorted(e.name.removesuffix(".json") for e in folder.iterdir() if e.name.endswith(".json"))
