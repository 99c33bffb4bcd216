"""The one version source of hosmc: ``pyproject.toml`` reads it (``[tool.setuptools.dynamic]``), so do the
package, ``hosmc --version`` and every metadata file. A module of its own so that no module inside hosmc
imports the package root.

:func:`code_fingerprint` identifies the code itself, for results kept on disk and resumed (sweeps, tuning
runs): the version number does not change while the code is edited, and a resumed run must not mix results
of two versions of a law.
"""

import functools
import hashlib
from pathlib import Path

__version__ = "0.1.0"


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 (hex) of hosmc's Python sources: every ``*.py`` file of the package, by relative path, outside
    ``__pycache__`` (where the compiled cache keeps the modules it generates, :mod:`hosmc.specialize_cache`).

    Any change to the code that computes a run changes it; so do changes that do not (a docstring), which
    costs a recomputation, never a wrong result. Computed once per process (about 150 files).
    """
    root = Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        if "__pycache__" in p.relative_to(root).parts:
            continue
        rel = p.relative_to(root).as_posix().encode()
        data = p.read_bytes()
        h.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()
