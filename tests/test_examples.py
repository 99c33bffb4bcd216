"""Every example runs and reaches the goal it checks for itself (a non-zero exit otherwise); the README's
Python examples run and print what they show."""

import doctest
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))


def test_there_are_examples() -> None:
    assert len(EXAMPLES) >= 3


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_and_meets_its_goal(path: Path) -> None:
    proc = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{path.name} failed:\n{proc.stdout}\n{proc.stderr}"
    assert "ok" in proc.stdout  # each example prints the run status


# -- the README's examples ------------------------------------------------------------------------

README = Path(__file__).parent.parent / "README.md"
_FENCE = re.compile(r"^```python\n(.*?)^```", re.M | re.S)
# ``print(expr)  # -> expected``: the example shows what it prints; the test checks it (doctest's ELLIPSIS rules)
_SHOWN = re.compile(r"^(?P<indent>\s*)print\((?P<expr>.*)\)\s*#\s*->\s*(?P<want>.*)$")


def readme_blocks() -> list[str]:
    """The README's ```python blocks, in order."""
    return _FENCE.findall(README.read_text(encoding="utf-8"))


def _with_checks(code: str) -> str:
    """``code`` with every ``print(x)  # -> want`` turned into a check of ``str(x)`` against ``want``."""
    out = []
    for line in code.splitlines():
        m = _SHOWN.match(line)
        if m:
            line = f"{m['indent']}__shown__(({m['expr']}), {m['want'].strip()!r})"
        out.append(line)
    return "\n".join(out) + "\n"


def _shown(value: object, want: str) -> None:
    got = str(value)
    assert doctest.OutputChecker().check_output(want + "\n", got + "\n", doctest.ELLIPSIS), (
        f"the README shows {want!r}, the code prints {got!r}"
    )


def test_readme_has_checked_examples() -> None:
    blocks = readme_blocks()
    assert len(blocks) >= 2
    assert sum(bool(_SHOWN.match(line)) for b in blocks for line in b.splitlines()) >= 2


@pytest.mark.parametrize("index", range(len(readme_blocks())), ids=lambda i: f"block{i}")
def test_readme_example_runs_and_prints_what_it_shows(
    index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    code = _with_checks(readme_blocks()[index])
    exec(compile(code, f"README.md block {index}", "exec"), {"__name__": "__readme__", "__shown__": _shown})
