"""The documentation site builds from the repository, warnings as errors.

``sphinx-build -W -b html docs <tmp>``: the Markdown pages of ``docs/`` (MyST), the API
reference of ``docs/reference/`` (autodoc of the numpy docstrings) and the command-line
reference (from :func:`hybridplan.cli.build_parser`). A broken link, a docstring that does not
parse, a page left out of the table of contents or a public name left out of the reference
fails the build or these tests.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hybridplan

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
REFERENCE = DOCS / "reference"
#: names of ``hybridplan.ompl`` documented besides ``hybridplan.__all__``
OMPL_NAMES = {"Environment", "HybridPlanner", "smooth_solution", "smooth_path"}
DIRECTIVE = re.compile(r"^\.\. auto(?:function|class|exception)::\s+(\S+)", flags=re.M)


def _documented() -> set[str]:
    names: set[str] = set()
    for page in REFERENCE.glob("*.md"):
        names |= set(DIRECTIVE.findall(page.read_text()))
    return names


def test_reference_names_every_public_name():
    documented = _documented()
    public = {f"hybridplan.{n}" for n in hybridplan.__all__ if n != "__version__"}
    ompl = {f"hybridplan.ompl.{n}" for n in OMPL_NAMES}
    # hybridplan.HybridPlanner is hybridplan.ompl.HybridPlanner: documented once, there
    also = {f"hybridplan.{n}" for n in OMPL_NAMES if f"hybridplan.{n}" in public}
    assert public - documented - also == set(), "add these to a page of docs/reference/"
    assert ompl - documented == set(), "add these to docs/reference/ompl.md"
    schemas = {f"hybridplan.schemas.{n}" for n in ("problems", "schema")}
    assert documented - public - ompl - schemas == set(), "documented names that are not public"


def _toctree_entries(page: Path) -> set[str]:
    entries: set[str] = set()
    for body in re.findall(r"^:::\{toctree\}\n(.*?)^:::$", page.read_text(), flags=re.S | re.M):
        entries |= {ln.strip() for ln in body.splitlines() if ln.strip() and ln[0] != ":"}
    return entries


def test_every_page_is_in_the_table_of_contents():
    listed = _toctree_entries(DOCS / "index.md")
    pages = {p.stem for p in DOCS.glob("*.md")} - {"index"}
    assert pages - listed == set(), "add these pages to a toctree of docs/index.md"
    ref = _toctree_entries(REFERENCE / "index.md")
    ref_pages = {p.stem for p in REFERENCE.glob("*.md")} - {"index", "cli"}
    assert ref_pages - ref == set(), "add these pages to the toctree of docs/reference/index.md"


def test_site_builds_without_warnings(tmp_path):
    pytest.importorskip("sphinx", reason="the docs build needs sphinx: pip install -e '.[docs]'")
    for ext in ("myst_parser", "furo", "sphinxarg"):
        pytest.importorskip(ext, reason=f"the docs build needs {ext}: pip install -e '.[docs]'")
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    out = tmp_path / "html"
    t0 = time.perf_counter()
    run = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html"]
        + ["-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    took = time.perf_counter() - t0
    assert run.returncode == 0, f"sphinx-build -W failed:\n{run.stderr[-6000:]}"
    assert took < 120, f"the docs build took {took:.0f} s"
    for page in ("index", "getting-started", "reference/cli", "reference/solve"):
        assert (out / f"{page}.html").is_file(), page
    # the reference holds the generated entries, not empty pages
    solve = (out / "reference" / "solve.html").read_text()
    assert 'id="hybridplan.solve"' in solve and "Parameters" in solve
    cli = (out / "reference" / "cli.html").read_text()
    assert "--deadline" in cli and "timeout" in cli


#: public names whose examples do not run yet, and why (strict: a fixed one must leave the list)
BROKEN_EXAMPLES: dict[str, str] = {}


def _public_objects() -> list[tuple[str, object]]:
    import hybridplan.ompl

    names = [(n, getattr(hybridplan, n)) for n in hybridplan.__all__ if n != "__version__"]
    names += [(f"ompl.{n}", getattr(hybridplan.ompl, n)) for n in sorted(OMPL_NAMES)]
    return names


@pytest.mark.parametrize("name,obj", _public_objects(), ids=[n for n, _ in _public_objects()])
def test_docstring_examples_run(name, obj, monkeypatch):
    """The ``Examples`` of every public name run as written (doctest, from the repository)."""
    import doctest

    if name in BROKEN_EXAMPLES:
        pytest.xfail(BROKEN_EXAMPLES[name])
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    finder = doctest.DocTestFinder(recurse=False)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    runner = doctest.DocTestRunner(optionflags=flags)
    for test in finder.find(obj, name, globs={}):
        runner.run(test)
    assert runner.failures == 0, f"{name}: {runner.failures} example(s) failed (output above)"
    if "Examples\n" in (obj.__doc__ or ""):
        assert runner.tries > 0, f"{name}: an Examples section without a >>> line"
