"""Sphinx configuration of the activecath documentation site (``make docs``).

Why Sphinx with the PyData theme (and not mkdocs-material): every piece the site needs is a
maintained Sphinx extension that reads our own sources, so nothing is written twice —
numpydoc renders the numpydoc docstrings the code uses throughout; sphinx-gallery runs the
scripts in ``examples/`` at build time and captures their figures (the gallery, including the
viewer screenshots); sphinx-argparse documents the CLI from ``activecath.cli.app.build_parser``;
myst-parser keeps the existing Markdown pages as they are. The build is strict: ``-W`` turns
every warning into an error.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import activecath  # noqa: E402

project = "activecath"
author = "activecath developers"
copyright = "activecath developers, MIT licence"  # noqa: A001 (Sphinx's name)
release = version = activecath.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
    "activecath_docs",  # docs/_ext: the design-file reference and the model table, from the code
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**/*.ipynb", "gallery/*.py", "gallery/*.zip", "gallery/*.json",
                    "gallery/*.md5", "gallery/*.codeobj.json"]
root_doc = "index"

myst_enable_extensions = ["dollarmath", "amsmath", "deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc shows the types from the docstrings
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples"),
    "gallery_dirs": str(HERE / "gallery"),
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "plot_gallery": "True",
}

html_theme = "pydata_sphinx_theme"
html_title = "activecath"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_with_keys": False,
    "header_links_before_dropdown": 4,
    "show_toc_level": 2,
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
