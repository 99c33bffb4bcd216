"""The layout of hosmc.paper: layered modules, no import of the command line, no metric rule of its own."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "hosmc"

#: The layers of hosmc.paper, top first, as its package docstring lists them.
LAYERS = (
    "pipeline", "regen", "report", "tuned", "fair", "figures", "assumptions", "tables", "claims", "compare",
    "envelope", "fmt", "runs", "evidence", "data",
)  # fmt: skip


def _imports(path: Path, package: str) -> set[str]:
    """Every module a source file imports (function-level imports included), as absolute names."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def test_no_import_cycle_between_cli_and_the_paper() -> None:
    """paper/ and scenario_io never import the command line; cli imports them (one direction)."""
    files = [*(SRC / "paper").glob("*.py"), SRC / "scenario_io.py"]
    for f in files:
        pkg = "hosmc.paper" if f.parent.name == "paper" else "hosmc"
        bad = {m for m in _imports(f, pkg) if m == "hosmc.cli" or m.startswith("hosmc.cli.")}
        assert not bad, (f.name, bad)
    assert not (SRC / "reproduce.py").exists()
    cli_imports = _imports(SRC / "cli.py", "hosmc")
    assert "hosmc.scenario_io" in cli_imports and not any(m.startswith("hosmc.reproduce") for m in cli_imports)


def test_no_metric_rule_in_the_paper_package() -> None:
    """The paper takes every metric from hosmc.metrics.evaluate; no window slicing or spectra of its own."""
    for f in (SRC / "paper").glob("*.py"):
        text = f.read_text()
        for word in ("window_slice", "np.fft", "rfft", "trapezoid(", "hm.evaluate("):
            assert word not in text, (f.name, word)


def test_paper_modules_import_only_lower_layers() -> None:
    import hosmc.paper

    doc = hosmc.paper.__doc__ or ""
    listed = [line.split()[0] for line in doc.splitlines() if line.startswith("    ") and line.split()]
    assert listed == list(LAYERS)
    assert {f.stem for f in (SRC / "paper").glob("*.py")} == {*LAYERS, "__init__"}
    for i, name in enumerate(LAYERS):
        used = {m.split(".")[2] for m in _imports(SRC / "paper" / f"{name}.py", "hosmc.paper")
                if m.startswith("hosmc.paper.") and m.split(".")[2] in LAYERS}  # fmt: skip
        above = used & set(LAYERS[: i + 1])
        assert not above, f"hosmc.paper.{name} imports {sorted(above)}, which are not below it"
