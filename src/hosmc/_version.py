"""The one version source of hosmc: ``pyproject.toml`` reads it (``[tool.setuptools.dynamic]``), so do the
package, ``hosmc --version`` and every metadata file. A module of its own so that no module inside hosmc
imports the package root."""

__version__ = "0.1.0"
