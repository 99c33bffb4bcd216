"""The README's layer diagram is the import graph: a module imports only from its own layer and the layers above
it, and no two top-level modules or subpackages import each other (directly or through others)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "hosmc"


def readme_layers() -> list[tuple[str, set[str]]]:
    """``[(layer, {unit, ...}), ...]`` from the block between the README's layer markers, top layer first."""
    text = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- layers -->\n```\n(.*?)```\n<!-- /layers -->", text, re.S)
    assert m, "README.md has no layer diagram between <!-- layers --> and <!-- /layers -->"
    out = []
    for line in m.group(1).splitlines()[1:]:  # the first line is the header
        name, _, mods = line.partition(" ")
        out.append((name, {u.strip() for u in mods.split(",") if u.strip()}))
    return out


def unit_of(path: Path) -> str:
    """The top-level unit of a source file: ``simulator``, ``controllers``, ``paper``; the root is ``hosmc``."""
    rel = path.relative_to(SRC)
    return "hosmc" if rel.parts == ("__init__.py",) else rel.parts[0].removesuffix(".py")


def imported_units(path: Path) -> set[str]:
    package = ".".join(["hosmc", *path.relative_to(SRC).parent.parts])
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [mod] if node.module else [f"{mod}.{a.name}" for a in node.names]
        for n in names:
            parts = n.split(".")
            if parts[0] == "hosmc":
                out.add(parts[1] if len(parts) > 1 else "hosmc")
    return out


def graph() -> dict[str, set[str]]:
    g: dict[str, set[str]] = {}
    for p in SRC.rglob("*.py"):
        if "__pycache__" in p.relative_to(SRC).parts:  # the compiled cache's generated modules are no units
            continue
        u = unit_of(p)
        g.setdefault(u, set()).update(imported_units(p) - {u})
    return g


def test_every_unit_is_in_the_diagram_once():
    layers = readme_layers()
    listed = [u for _, units in layers for u in units]
    assert len(listed) == len(set(listed)), listed
    assert set(listed) == set(graph()), (set(graph()) - set(listed), set(listed) - set(graph()))


def test_imports_go_only_to_the_same_or_a_higher_layer():
    layer = {u: i for i, (_, units) in enumerate(readme_layers()) for u in units}
    bad = [(u, v) for u, deps in graph().items() for v in deps if layer[v] > layer[u]]
    assert not bad, bad


def test_no_import_cycle_between_units():
    g = graph()
    state: dict[str, int] = {}

    def visit(u: str, path: list[str]) -> None:
        state[u] = 1
        for v in sorted(g[u]):
            assert state.get(v) != 1, " -> ".join([*path, u, v])
            if v not in state:
                visit(v, [*path, u])
        state[u] = 2

    for u in sorted(g):
        if u not in state:
            visit(u, [])
