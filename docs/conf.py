"""Sphinx configuration of the activevertex documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (``tests/test_docs.py``
runs the same build with warnings as errors). The tables of the performance and validation
pages are rendered at build time from the benchmark scripts' JSON files in
``benchmarks/results/`` by ``benchmarks/tables.py``.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import activevertex

HERE = Path(__file__).resolve().parent
# The API pages are generated afresh by every build: pages left by an earlier build of
# modules since moved would be orphans (a warning, so an error).
shutil.rmtree(HERE / "generated", ignore_errors=True)
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(HERE / "_ext"))

import tables  # noqa: E402  (benchmarks/tables.py)

os.environ.setdefault("MPLBACKEND", "Agg")

project = "activevertex"
author = "activevertex contributors"
copyright = "activevertex contributors"
release = activevertex.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated/README.md", "**.ipynb_checkpoints"]
templates_path = ["_templates"]

# MyST: $…$ maths, ::: fences, definition lists; headings get anchors for links.
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# API reference: one page per module, class and function, from the numpydoc docstrings.
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "reset_argv": "gallery_args.reset_argv",  # docs/_ext: a script's files go to a temp dir
    "examples_dirs": str(ROOT / "examples" / "gallery"),
    "gallery_dirs": "gallery",
    "filename_pattern": r".*\.py$",  # run every example (each takes a few seconds)
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "backreferences_dir": None,
}

html_theme = "pydata_sphinx_theme"
html_title = f"activevertex {release}"
html_static_path = ["_static"]
html_theme_options = {
    "github_url": "https://github.com/activevertex/activevertex",
    "navigation_with_keys": False,
    "show_toc_level": 2,
}
html_show_sourcelink = False


def _write_tables(app):  # noqa: ANN001
    """Render the benchmark tables (Markdown) into docs/_generated before the pages are read."""
    tables.write_docs_tables(HERE / "_generated")


def setup(app):  # noqa: ANN001
    app.connect("builder-inited", _write_tables)
