"""Sphinx configuration of the hybridplan documentation.

Build the site from the repository root with ``sphinx-build -W -b html docs docs/_build/html``
(``tests/test_docs_site.py`` does the same, warnings as errors). The pages are the Markdown
files of this folder (MyST); ``reference/`` holds the API reference (autodoc, numpy docstrings)
and the command-line reference (generated from :func:`hybridplan.cli.build_parser`).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

from docutils import nodes  # noqa: E402
from docutils.statemachine import StringList  # noqa: E402
from sphinx.util.docutils import SphinxDirective  # noqa: E402

import hybridplan  # noqa: E402

project = "hybridplan"
author = "the hybridplan authors"
copyright = "the hybridplan authors, BSD-3-Clause"  # noqa: A001
release = hybridplan.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinxarg.ext",
]

root_doc = "index"
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "examples", "Thumbs.db", ".DS_Store"]

# MyST: ``page.md#a-heading`` links resolve to the heading's slug (as on GitHub);
# ``:::`` fences hold directives, so that the pages' ``` fences stay code.
myst_heading_anchors = 4
myst_enable_extensions = ["colon_fence"]

# autodoc: numpy docstrings, members in source order, signatures without the type hints
# (the parameter lists carry them).
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_preserve_defaults = True

# ``--flag`` stays two hyphens, ``'`` stays straight: the pages quote commands.
smartquotes = False

html_theme = "furo"
html_title = f"hybridplan {release}"
html_show_sourcelink = False


class ExitCodes(SphinxDirective):
    """``exit-codes``: the table of the command's exit statuses, made from
    :data:`hybridplan.cli.EXIT_CODES`, so that the page cannot drift from the code."""

    def run(self):
        from hybridplan.cli import EXIT_CODES

        lines = [".. list-table::", "   :header-rows: 1", "", "   * - status", "     - meaning"]
        for code, what in EXIT_CODES.items():
            lines += [f"   * - ``{code}``", f"     - {what}"]
        box = nodes.container()
        self.state.nested_parse(StringList(lines, source="hybridplan.cli.EXIT_CODES"), 0, box)
        return box.children


def setup(app):
    app.add_directive("exit-codes", ExitCodes)
    return {"parallel_read_safe": True}
