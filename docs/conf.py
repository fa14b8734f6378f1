"""Sphinx configuration of dirinv's manual (``make docs``).

Pages are Markdown (MyST); the API reference is generated from the package's numpydoc
docstrings at build time (``_ext/dirinv_api.py``), and so are the command line's ``--help``
(``_ext/dirinv_cli.py``), the figures (``_ext/dirinv_figures.py``) and the benchmark table
and plot (``_ext/dirinv_bench.py``). The build runs with warnings as errors and nitpicky
cross-references (``make docs``: ``-W --keep-going -n``), so a broken link, a reference to
a name that does not exist or a docstring numpydoc cannot parse fails it.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

# The reference documents dirinv.torch, dirinv.dask and dirinv.plot, so their optional
# dependencies must be importable: say exactly what to install rather than fail on a
# warning deep in autodoc.
_missing = [
    m
    for m in ("dirinv", "torch", "dask", "distributed", "matplotlib")
    if importlib.util.find_spec(m) is None
]
if _missing:
    raise RuntimeError(
        f'the manual needs {", ".join(_missing)}: pip install -e ".[docs]" '
        "(the docs extra brings Sphinx, the theme, torch, dask and matplotlib)"
    )

import dirinv  # noqa: E402

project = "dirinv"
author = "the dirinv authors"
copyright = "2026, the dirinv authors"
release = version = dirinv.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "dirinv_api",
    "dirinv_cli",
    "dirinv_figures",
    "dirinv_bench",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build"]
templates_path: list[str] = []

# MyST: headings get anchors (#install), so [text](page.md#anchor) links are checked.
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3

# autodoc + numpydoc. Signatures without type hints: numpydoc's Parameters section says
# each type in words (shapes, dtypes), and the hints' typing aliases are not pages here.
autodoc_typehints = "none"
autodoc_member_order = "bysource"
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Nitpicky, with two kinds of target left out on purpose: dirinv's private modules (named
# in docstrings to say where something lives; not part of the API, so not in the reference),
# the standard library's and third-party packages' objects (no intersphinx: the build runs
# offline).
nitpicky = True
_external = (
    r"(numpy|np|matplotlib|torch|dask|distributed|scipy|smplx|pathlib|os|typing|collections"
    r"|concurrent|argparse|enum|dataclasses|io|zipfile|builtins)(\..+)?"
)
# Private helpers of dirinv.humanml3d._build that read_index's docstring names.
nitpick_ignore = [("py:data", "INDEX_COLUMNS"), ("py:func", "source_file")]
nitpick_ignore_regex = [
    (r"py:.*", r"dirinv(\.\w+)*\._\w+(\..+)?"),
    (r"py:.*", _external),
]

html_theme = "pydata_sphinx_theme"
html_title = f"dirinv {release}"
html_static_path = ["_static"]
# The theme logs a console error on a first visit without a default mode.
html_context = {"default_mode": "auto"}
html_theme_options = {
    "navigation_with_keys": False,
    "header_links_before_dropdown": 5,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
# The guides are single pages: no left column (their tables get the width); the reference
# keeps its module list.
html_sidebars = {"*": [], "api/**": ["sidebar-nav-bs"]}
html_show_sourcelink = False
