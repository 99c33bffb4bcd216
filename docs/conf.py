"""Sphinx configuration of the API reference (``make docs`` -> ``docs/_build/html``).

The reference is generated from the numpydoc docstrings: ``autosummary`` walks the ``hosmc`` package
recursively, so a new module appears without editing this file. The Markdown guides beside this file
(scenario and study files, the reconstruction of the paper) are read by MyST.
"""

from __future__ import annotations

import hosmc

project = "hosmc"
author = "the hosmc developers"
copyright = "2026, the hosmc developers"  # noqa: A001  (Sphinx's name)
release = hosmc.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "reproduction"]
templates_path = ["_templates"]

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"undoc-members": False}  # members: per module, in the template
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types and units
numpydoc_show_class_members = False  # autodoc lists the members once
numpydoc_class_members_toctree = False
myst_heading_anchors = 3

html_theme = "alabaster"
html_title = f"hosmc {release}"
html_static_path: list[str] = []
