"""Sphinx configuration of propgeo_occ's documentation site: the guides are the README's
sections (one source, included), the API reference comes from the docstrings, the benchmark
tables from bench-results/, and the code examples run as doctests (``-b doctest``).

Build: ``pip install ".[docs]"`` then ``python -m sphinx -W -b html docs docs/_build/html``
(``.ci/run`` does, with warnings as errors, and runs the doctests)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from propgeo_occ import __version__  # noqa: E402

project = "propgeo_occ"
author = "the propgeo_occ developers"
copyright = "2026, the propgeo_occ developers"  # noqa: A001
version = release = __version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.doctest",
              "sphinx.ext.mathjax"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
# the README's links to files of the repository; its sections start at ### inside a guide page;
# short names such as ``area`` in docstrings' types that several classes carry
suppress_warnings = ["myst.xref_missing", "myst.header", "ref.python"]

napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True
# the groups of settings.Tolerances' docstring, read as parameter lists
napoleon_custom_sections = [(name, "params_style") for name in (
    "Quadrature", "Closure of solids", "Comparisons and verdicts", "Input geometry", "Plane figures")]  # "Attributes" as fields: dataclass fields are not described twice
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}

html_theme = "alabaster"
html_title = f"propgeo_occ {version}"
html_static_path: list[str] = []
html_theme_options = {"page_width": "1180px", "sidebar_width": "230px"}

doctest_global_setup = "import math\nimport propgeo_occ as pg"


def _absolute_values(app, what, name, obj, options, lines) -> None:
    """Docstrings write absolute values as |x| (plain text in the source): not RST substitutions."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app) -> None:
    app.connect("autodoc-process-docstring", _absolute_values)
