"""Sphinx configuration of the eha-analysis reference (``make docs``: docs/_build/html).

Notebooks: rendered, not executed (``nb_execution_mode = "off"``). The repository stores
them without outputs, so the pages show their code and text only; executing the five with
``jupyter nbconvert --execute`` took 74 s here, more than the build
may cost (about 60 s), for pages that the report renders executed
anyway: ``make report REPORT_FLAGS=--notebooks`` executes them
(reports/notebooks/*.html).
"""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the checkout's package, also without an install
sys.path.insert(0, str(ROOT / "docs" / "_ext"))  # cli_reference: the parser for sphinx-argparse

import eha_analysis  # noqa: E402

project = "eha-analysis"
author = "eha-analysis developers"
copyright = "eha-analysis developers, MIT licence"
release = version = eha_analysis.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
    "sphinxarg.ext",
]

# Markdown (myst) and notebooks (myst-nb); paper-notes.md links to its own sections.
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath", "amsmath"]
nb_execution_mode = "off"  # see the module docstring: rendered unexecuted

exclude_patterns = ["_build", "**.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]

# The API reference: autodoc with numpydoc's sections; members listed by autodoc
# (numpydoc's own member tables would need autosummary stub pages).
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc Parameters sections carry the types
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"eha-analysis {release}"
html_static_path = []
html_theme_options = {"description": "Underwater electro-hydrostatic actuator workbench",
                      "fixed_sidebar": True}

# Figures stay closed in a build without a display.
os.environ.setdefault("MPLBACKEND", "Agg")

# Smart quotes would print "--params" as an en dash in the CLI reference and the guide.
smartquotes = False

templates_path = ["_templates"]  # page.html: the "not executed" note on notebook pages


def data_docstring(app, what, name, obj, options, lines):
    """A constant of ``eha_analysis.__all__`` (``CONTROLLERS``, ``__version__``) is documented
    by its ``#:`` comment where it is defined, not by the docstring of its type (tuple, str)."""
    if what != "data" or not name.startswith("eha_analysis."):
        return
    from sphinx.pycode import ModuleAnalyzer

    short = name.rpartition(".")[2]
    module = eha_analysis._API.get(short, "eha_analysis")  # __version__: the package's own
    doc = ModuleAnalyzer.for_module(module).find_attr_docs().get(("", short))
    if doc:
        lines[:] = list(doc)


def setup(app):
    app.connect("autodoc-process-docstring", data_docstring)
