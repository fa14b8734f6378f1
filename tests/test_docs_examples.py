"""The manual's and the README's examples run, their command lines parse, their links resolve.

- Every ```python block of ``docs/*.md`` and ``README.md`` runs, in page order, in one
  namespace per page, from an empty folder. A block right after a
  ``<!-- not run: REASON -->`` comment is left out (it needs the user's files or a cluster)
  and must say why; a page whose blocks import an optional dependency that is missing
  (torch, dask, matplotlib) is skipped with the reason.
- Every ``dirinv ...`` line of a ```bash block is parsed by the real parser
  (``dirinv.cli.build_parser``), so a renamed or removed option fails here.
- Every relative link of the README and the guides names a file that exists (Sphinx checks
  the guides' links to pages and headings too, when ``make docs`` builds them).
"""

from __future__ import annotations

import importlib.util
import re
import shlex
from pathlib import Path

import pytest
from helpers import REPO

DOCS = REPO / "docs"
PAGES = sorted(DOCS.glob("*.md")) + [REPO / "README.md"]
NOT_RUN = re.compile(r"<!-- not run: (.*?) -->")
OPTIONAL = {
    "torch": "torch",
    "dask": "dask",
    "distributed": "distributed",
    "matplotlib": "matplotlib",
}

if not DOCS.is_dir():  # the tests copied out of the tree (make test-wheel) without docs/
    pytest.skip(f"no manual at {DOCS}", allow_module_level=True)


def blocks(path: Path, lang: str):
    """(code, reason-not-run or None) of each fenced block of ``lang`` in a page.

    Fences are read line by line, so directive blocks (```{figure}) pair up like any other.
    """
    out = []
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            info = line[3:].strip()
            end = i + 1
            while end < len(lines) and lines[end].strip() != "```":
                end += 1
            if info == lang:
                before = lines[i - 1] if i else ""
                reason = NOT_RUN.fullmatch(before.strip())
                out.append(("\n".join(lines[i + 1 : end]) + "\n", reason and reason[1]))
            i = end + 1
        else:
            i += 1
    return out


def _needs(code: str):
    """Optional packages a block imports (``import torch``, ``from dask ...``, ``dirinv.plot``)."""
    found = set()
    for mod in re.findall(r"^\s*(?:import|from)\s+([\w.]+)", code, re.M):
        top = mod.split(".")[0]
        if top in OPTIONAL:
            found.add(OPTIONAL[top])
        if mod.startswith("dirinv.torch"):
            found.add("torch")
        if mod.startswith("dirinv.dask"):
            found.update(("dask", "distributed"))
        if mod.startswith("dirinv.plot"):
            found.add("matplotlib")
    if re.search(r"\bdirinv\.(plot)\.", code):
        found.add("matplotlib")
    return found


RUNNABLE = [p for p in PAGES if blocks(p, "python")]


def test_every_page_with_examples_is_found():
    names = {p.name for p in RUNNABLE}
    assert {"getting-started.md", "direction.md", "torch.md", "corpus.md", "README.md"} <= names


def test_not_run_blocks_say_why():
    for page in PAGES:
        for _, reason in blocks(page, "python"):
            if reason is not None:
                assert len(reason.strip()) > 10, f"{page.name}: a not-run block gives no reason"


@pytest.mark.parametrize("page", RUNNABLE, ids=lambda p: p.name)
def test_python_examples_run(page, tmp_path, monkeypatch):
    code = [(c, r) for c, r in blocks(page, "python")]
    runnable = [c for c, reason in code if reason is None]
    if not runnable:
        pytest.skip(f"{page.name}: every block needs the user's files")
    needs = set().union(*(_needs(c) for c in runnable))
    missing = sorted(m for m in needs if importlib.util.find_spec(m) is None)
    if missing:
        pytest.skip(f"{page.name}'s examples need {', '.join(missing)}")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    for i, block in enumerate(runnable):
        exec(compile(block, f"{page.name} (python block {i + 1})", "exec"), namespace)  # noqa: S102


def _command_lines(code: str):
    """The ``dirinv ...`` command lines of a bash block, continuations joined, comments cut."""
    joined = re.sub(r"\\\n\s*", " ", code)
    for line in joined.splitlines():
        for part in re.split(r"&&|;", line):
            words = shlex.split(part, comments=True)
            if words and words[0] == "dirinv":
                yield words[1:]


COMMANDS = [
    (page, argv)
    for page in PAGES
    for code, _ in blocks(page, "bash")
    for argv in _command_lines(code)
]


def test_command_lines_are_found():
    subcommands = {argv[0] for _, argv in COMMANDS if argv}
    assert {"analyze", "features", "humanml3d"} <= subcommands, subcommands


@pytest.mark.parametrize(
    "page, argv", COMMANDS, ids=[f"{p.name}: dirinv {' '.join(a)}"[:80] for p, a in COMMANDS]
)
def test_command_lines_parse(page, argv):
    from dirinv.cli import build_parser

    if "--help" in argv or "--version" in argv:
        return
    try:
        build_parser().parse_args(argv)
    except SystemExit as e:  # argparse's way of saying no
        pytest.fail(f"{page.name}: `dirinv {' '.join(argv)}` does not parse (exit {e.code})")


LINK = re.compile(r"\]\((?!https?:|#|mailto:)([^)#\s]+)(#[^)]*)?\)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_name_files_that_exist(page):
    text = page.read_text(encoding="utf-8")
    for target, _ in LINK.findall(text):
        if target.startswith("api/generated/"):  # made by the docs build
            continue
        assert (page.parent / target).exists(), f"{page.name} links to missing {target}"


def test_the_readme_is_a_front_door():
    """Under 250 lines, opening with the two commands a new user types, exactly."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    lines = text.splitlines()
    assert len(lines) < 250, f"README.md has {len(lines)} lines: move detail into docs/"
    first_block = text.split("```bash\n", 1)[1].split("```", 1)[0]
    commands = [line.split("#", 1)[0].strip() for line in first_block.splitlines()]
    assert commands == [
        "pip install . && dirinv analyze",
        'pip install ".[test]" && python -m pytest -q',
    ]
    assert text.index("```bash") < text.index("\n## "), "the commands come before any section"
    # Every page of the manual is linked from it.
    for page in ("getting-started", "direction", "conventions", "torch", "humanml3d", "corpus",
                 "performance", "study", "architecture"):  # fmt: skip
        assert f"(docs/{page}.md" in text, page
