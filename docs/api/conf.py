"""Sphinx configuration of the jaxship API reference (generated from the docstrings).

Build:  python -m sphinx -W -b html docs/api docs/api/_build
(tests/test_api_docs.py builds it with warnings as errors.)

The docstrings are plain text, not reStructuredText, so each one is shown as
written (a literal block): the reference never depends on reST markup in
the code and the build never warns about it.
"""

import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, ROOT)

from jaxship._version import __version__  # noqa: E402

project = "jaxship"
author = "the jaxship authors"
copyright = "2026, the jaxship authors (MIT License)"
release = version = __version__

extensions = ["sphinx.ext.autodoc"]
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # signatures as written; the types are in the docstrings
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path = []


def _literal(app, what, name, obj, options, lines):
    """Show each docstring verbatim: an indented literal block after '::'."""
    if not any(line.strip() for line in lines):
        return
    body = ["    " + line if line.strip() else "" for line in lines]
    lines[:] = ["::", ""] + body + [""]


def setup(app):
    app.connect("autodoc-process-docstring", _literal)
