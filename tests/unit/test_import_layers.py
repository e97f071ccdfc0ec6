"""Every import in `server/` points down the layer list of docs/architecture.md ("Layers").

The list is read from the page itself, so the drawing and the code cannot drift apart. Imports are
read with `ast` from every module, function-level and TYPE_CHECKING imports included: a late
import is still a dependency.
"""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SERVER = ROOT / "server"


def layers() -> list[list[str]]:
    """The rows of the layers block, top first, each a list of module names (`server.db`, …)."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## Layers", 1)[1]
    block = section.split("```", 2)[1]
    rows = []
    for line in block.strip().splitlines():
        names = re.split(r"\s{2,}", line.strip())
        row = []
        for name in names:
            if not re.fullmatch(r"[a-z0-9_]+(/|\.py)", name):
                break  # the row's description
            stem = name.removesuffix("/").removesuffix(".py")
            row.append("server" if stem == "__init__" else f"server.{stem}")
        rows.append(row)
    return rows


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def modules() -> frozenset[str]:
    return frozenset(module_name(p) for p in SERVER.rglob("*.py"))


@cache
def imports(path: Path) -> set[tuple[str, int]]:
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    return imports_in(path.read_text(encoding="utf-8"), package)


def imports_in(source: str, package: str) -> set[tuple[str, int]]:
    """(module imported, line) for every import of `server.*` in a module of `package`;
    `from server import x` counts as importing `server.x` when x is a module."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {(alias.name, node.lineno) for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add((sub if sub in modules() else target, node.lineno))
    return {(t, line) for t, line in found if t == "server" or t.startswith("server.")}


def layer_of(module: str, rows: list[list[str]]) -> int:
    """Index of the row holding `module` (0 = top), by its longest listed prefix (`server` itself
    is only the package's `__init__`)."""
    best, index = "", None
    for i, row in enumerate(rows):
        for name in row:
            inside = module == name or (name != "server" and module.startswith(name + "."))
            if inside and len(name) > len(best):
                best, index = name, i
    assert index is not None, f"{module} is in no row of the layers in docs/architecture.md"
    return index


def upward_edges() -> list[str]:
    rows = layers()
    edges = []
    for path in sorted(SERVER.rglob("*.py")):
        source = module_name(path)
        for target, line in sorted(imports(path)):
            if layer_of(target, rows) < layer_of(source, rows):
                edges.append(f"{path.relative_to(ROOT)}:{line}: {source} imports {target}")
    return edges


def test_layer_list_covers_every_package() -> None:
    rows = layers()
    assert len(rows) >= 8
    for path in SERVER.iterdir():
        if path.suffix == ".py" or (path / "__init__.py").exists():
            layer_of(module_name(path if path.suffix == ".py" else path / "__init__.py"), rows)


def test_no_import_points_up_the_layers() -> None:
    assert upward_edges() == []


def test_the_checker_sees_an_upward_import() -> None:
    """The parser catches a function-level import, a relative one and `from server import x`."""
    rows = layers()
    source = "def late():\n    from server.realtime import hub\n\nfrom ..api import schemas\nfrom server import app\n"
    found = {t for t, _ in imports_in(source, "server.games")}
    assert found == {"server.realtime.hub", "server.api.schemas", "server.app"}
    games = layer_of("server.games.probe", rows)
    assert all(layer_of(t, rows) < games for t in found)
