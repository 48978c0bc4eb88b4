"""Sphinx configuration of the API reference (docs/reference): generated from the docstrings
of the package by autodoc and autosummary; built by test.sh with warnings as errors."""

project = "softvalve-analog"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary"]
autosummary_generate = True
# a package that re-exports (analog.circuit) is documented where each object is defined, once
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False,
                           "ignore-module-all": True}
# the signatures as written: the code's annotations use PEP 604 unions and forward references
autodoc_typehints = "signature"
autodoc_member_order = "bysource"
# the docstrings name objects in ``double backticks`` (literal text), never as cross-references
default_role = "literal"
html_theme = "alabaster"
exclude_patterns = ["_build"]


def _bars_as_text(app, what, name, obj, options, lines):
    """The docstrings write |x| for an absolute value or a norm, never an RST substitution:
    escape the bar so docutils reads it as text."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _bars_as_text)
