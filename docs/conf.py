"""Sphinx configuration of the maglev-drake documentation (built offline by ``make docs``).

The Validation and Performance pages and the guide pages' figures are generated at build time
(``_scripts/``) into ``_generated/``; the gallery (sphinx-gallery) runs every ``examples/plot_*.py``. Nothing is
fetched from the network: no intersphinx (the build is offline and no inventory of numpy,
scipy, xarray or pydrake ships with it), MathJax served from the build (sphinx-mathjax-offline).
``MAGLEV_DOCS_QUICK=1`` skips the computations (gallery not run, Validation page a stub), for a
quick look at the pages: ``MAGLEV_DOCS_QUICK=1 .venv/bin/sphinx-build -b html docs /tmp/site``.
"""

import os
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_scripts"))
os.environ.setdefault("MPLBACKEND", "Agg")

import docstrings  # noqa: E402  (docs/_scripts/docstrings.py)
import generate  # noqa: E402  (docs/_scripts/generate.py)

(HERE / "_generated" / "extra").mkdir(parents=True, exist_ok=True)
# numpydoc parsing Drake's own docstrings (inherited members) finds sections it does not know
warnings.filterwarnings("ignore", message="Unknown section", category=UserWarning)

project = "maglev-drake"
author = "maglev-drake contributors"
copyright = "maglev-drake contributors, BSD-3-Clause"
release = version = "0.1.0"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
highlight_language = "text"   # docstrings' literal blocks are equations, not Python
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store"]   # _generated: included
# Guide pages are plain MyST written by many hands: a page may start at ## or skip a heading
# level, show a JSON fragment with "..." or link to a source file outside docs/. Those are not
# errors of the site; every other warning is.
suppress_warnings = ["myst.header", "misc.highlighting_failure", "myst.xref_missing"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "none"
autodoc_mock_imports = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "plot_gallery": "True",
    "matplotlib_animations": False,
    "show_memory": False,
    "min_reported_time": 1,
    "image_scrapers": ("matplotlib", "gallery_scraper.figure_scraper"),
}

if os.environ.get("MAGLEV_DOCS_QUICK"):
    sphinx_gallery_conf["plot_gallery"] = "False"

html_theme = "pydata_sphinx_theme"
html_title = "maglev-drake"
html_static_path = ["_static"]
html_css_files = ["custom.css"]
html_extra_path = ["_generated/extra"]     # the animation page the gallery writes
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 8,
    "footer_start": ["copyright"],
    "footer_end": [],
}
# pages without children: no empty navigation column, the equations and tables get the room
html_sidebars = {page: [] for page in ("index", "getting-started", "installation", "theory",
                                       "validation", "performance", "api", "user-guide",
                                       "development", "citing", "changelog", "troubleshooting")}
html_show_sourcelink = False
html_copy_source = False


def setup(app):
    """Generate the Validation and Performance pages before Sphinx reads the sources."""
    app.connect("builder-inited", lambda app: generate.main(HERE))
    app.connect("autodoc-process-docstring", docstrings.process, priority=400)
