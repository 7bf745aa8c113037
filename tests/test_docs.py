"""The documentation runs as written.

* every ``python`` block of each ``docs/*.md`` page runs, in order, in one namespace per page
  (working directory: the repository root);
* every ``sh`` block of the pages and the README is a list of ``hybridplan`` commands, each
  run in a scratch folder that sees the bundled ``worlds/``, ``scripts/`` and ``docs/``, and
  each must exit 0;
* ``yaml`` blocks parse; ``console`` and ``text`` blocks are output samples and are not run;
  every fenced block names its kind (the README's two command lines excepted);
* relative links between the pages and the README point at files and headings that exist.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
KINDS = {"python", "sh", "yaml", "console", "text"}
#: pages announced in the index that come with a later release
PENDING = {"results.md", "ompl.md"}
FENCE = re.compile(r"^```(\S*)\n(.*?)^```$", flags=re.S | re.M)


def blocks(path: Path, kind: str | None = None) -> list[tuple[str, str]]:
    found = FENCE.findall(path.read_text())
    return [(k, code) for k, code in found if kind is None or k == kind]


def test_docs_exist():
    names = {p.name for p in PAGES}
    assert {"index.md", "getting-started.md", "world-format.md", "api.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_block_names_its_kind(page):
    kinds = [k for k, _ in blocks(page)]
    assert set(kinds) <= KINDS, f"{page.name}: fences of kind {set(kinds) - KINDS}"


def test_readme_blocks_name_their_kind():
    unnamed = [code for k, code in blocks(ROOT / "README.md") if not k]
    assert len(unnamed) == 2  # the two commands, kept bare for .ci/run
    assert all(code.startswith("python3 -m venv .venv") for code in unnamed)


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p, "python")], ids=lambda p: p.name)
def test_python_blocks_run(page, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    namespace: dict = {"__name__": f"docs_{page.stem}"}
    for i, (_, code) in enumerate(blocks(page, "python")):
        try:
            exec(compile(code, f"{page.name} python block {i + 1}", "exec"), namespace)
        except Exception as e:  # name the block that failed
            raise AssertionError(f"{page.name} python block {i + 1} failed: {e!r}\n{code}") from e


def _commands(path: Path) -> list[str]:
    out = []
    for _, code in blocks(path, "sh"):
        for line in code.splitlines():
            words = shlex.split(line, comments=True)
            if not words:
                continue
            assert words[0] == "hybridplan", (
                f"{path.name}: sh block line {line!r} is not a hybridplan command "
                "(use a console block for commands that are not run)"
            )
            out.append(line)
    return out


SH_SOURCES = [ROOT / "README.md"] + PAGES
SH_CASES = [(p, line) for p in SH_SOURCES for line in _commands(p)]


def _hybridplan() -> str:
    exe = Path(sys.executable).parent / "hybridplan"
    return str(exe) if exe.exists() else (shutil.which("hybridplan") or "hybridplan")


@pytest.mark.parametrize(
    "source,line", SH_CASES, ids=[f"{p.name}:{line[:60]}" for p, line in SH_CASES]
)
def test_sh_blocks_run(source, line, tmp_path):
    for name in ("worlds", "scripts", "docs"):
        (tmp_path / name).symlink_to(ROOT / name)
    words = shlex.split(line, comments=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    run = subprocess.run(
        [_hybridplan(), *words[1:]],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, f"{source.name}: {line}\n{run.stdout}\n{run.stderr}"


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p, "yaml")], ids=lambda p: p.name)
def test_yaml_blocks_parse(page):
    for _, code in blocks(page, "yaml"):
        yaml.safe_load(code)


def _slug(heading: str) -> str:
    text = heading.strip().lower().replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = FENCE.sub("", path.read_text())
    return {_slug(h) for h in re.findall(r"^#+ (.+)$", text, flags=re.M)}


LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("source", SH_SOURCES, ids=lambda p: p.name)
def test_links_resolve(source):
    text = FENCE.sub("", source.read_text())
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue  # an external address
        file, _, anchor = target.partition("#")
        dest = (source.parent / file).resolve() if file else source
        if dest.name in PENDING and dest.parent == DOCS:
            continue
        assert dest.exists(), f"{source.name}: link to missing {target}"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{source.name}: no heading #{anchor} in {dest.name}"


def test_readme_is_short_and_keeps_the_test_command():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    block = re.search(r"<!-- test-command -->\n```\n(.*?)\n```\n<!-- /test-command -->", text, re.S)
    assert block is not None
    assert block.group(1) == (
        "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && "
        "OMP_NUM_THREADS=1 .venv/bin/python -m pytest -q -p no:cacheprovider"
    )
