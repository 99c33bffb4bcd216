"""The study package: one concept per module, imports only downward (no cycle), the public API at the top."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import hosmc.study

PKG = Path(hosmc.study.__file__).parent
# the documented layer order (hosmc.study's docstring): a module imports only modules before it
ORDER = ["progress", "spec", "store", "executors", "summary", "sweep", "command", "tune_spec", "tune_record",
         "tune_cost", "tune_optuna", "tune_dir", "tune_best", "tune_summary", "tune_plots", "tune"]


def _siblings(module: str) -> set[str]:
    tree = ast.parse((PKG / f"{module}.py").read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            out.add((node.module or "").split(".")[0])
    return out


def test_every_module_is_in_the_layer_order():
    assert sorted(p.stem for p in PKG.glob("*.py") if p.stem != "__init__") == sorted(ORDER)


@pytest.mark.parametrize("module", ORDER)
def test_modules_import_only_lower_layers(module):
    below = set(ORDER[: ORDER.index(module)])
    assert _siblings(module) <= below, f"{module} imports {_siblings(module) - below}"


def test_each_module_imports_on_its_own():
    code = "; ".join(f"import hosmc.study.{m}" for m in reversed(ORDER))
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_public_api_keeps_its_names():
    """``from hosmc.study import ...`` of every name that existed before the split still works."""
    names = ["Vary", "Study", "SweepResult", "load_study", "parse_study", "run_chunk", "run_sweep", "summarize",
             "summary_rows", "level_rows", "columns_of", "add_sweep_arguments", "sweep_command", "SUMMARY_METRICS",
             "StoreError"]  # fmt: skip
    assert [n for n in names if not hasattr(hosmc.study, n)] == []
    assert set(hosmc.study.__all__) <= set(dir(hosmc.study))
