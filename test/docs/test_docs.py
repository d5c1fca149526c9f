"""docs/ stays true to the code: named functions exist, paths exist, pointers into docs/ land.

Code points at the documentation as ``docs/<page>.md#<anchor>``; the pages name the functions
that implement each equation as dotted paths (``fracmon_ros.core.networks.tree.tree_compliance``)
and files as repository paths.  A rename on either side fails here instead of leaving a
reference that goes nowhere.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
SOURCES = ("fracmon_ros", "test", "benchmarks", "config", "launch", "msg_defs/msg", "tools",
           "Makefile", "README.md", "BENCHMARKS.md", "docs")

_POINTER = re.compile(r"docs/([\w-]+\.md)#([\w-]+)")
_LOCAL_LINK = re.compile(r"\]\(#([\w-]+)\)")
_DOTTED = re.compile(r"`(fracmon_ros(?:\.\w+)+)`")
_PATH = re.compile(r"`((?:fracmon_ros|test|benchmarks|config|msg_defs|docs)/[\w./-]+)`")


def anchors(page: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    out = set()
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            out.add(re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", title)))
    return out


def source_files() -> list[Path]:
    files: list[Path] = []
    for name in SOURCES:
        path = ROOT / name
        if path.is_file():
            files.append(path)
        elif path.is_dir():
            files += [p for p in path.rglob("*") if p.suffix in {".py", ".md", ".yaml", ".msg"}
                      and "__pycache__" not in p.parts]
    return files


def resolve(dotted: str) -> object:
    """Import the longest importable module prefix of ``dotted``, then follow attributes."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        defined_in = getattr(obj, "__module__", None)
        if parts[cut:] and defined_in and defined_in != ".".join(parts[:cut]):
            raise AttributeError(f"defined in {defined_in}, only imported here")
        return obj
    raise ModuleNotFoundError(dotted)


def test_the_pages_exist():
    assert {p.name for p in PAGES} >= {"science.md", "architecture.md", "ros_interface.md"}


def test_every_pointer_into_docs_lands_on_a_heading():
    known = {p.name: anchors(p) for p in PAGES}
    missing = []
    for path in source_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for page, anchor in _POINTER.findall(text):
            if anchor not in known.get(page, set()):
                missing.append(f"{path.relative_to(ROOT)}: docs/{page}#{anchor}")
    for page in PAGES:
        for anchor in _LOCAL_LINK.findall(page.read_text(encoding="utf-8")):
            if anchor not in known[page.name]:
                missing.append(f"docs/{page.name}: #{anchor}")
    assert not missing, "pointers to headings that do not exist:\n" + "\n".join(missing)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_named_functions_and_files_exist(page):
    text = page.read_text(encoding="utf-8")
    broken = []
    for dotted in sorted(set(_DOTTED.findall(text))):
        try:
            resolve(dotted)
        except (ImportError, AttributeError) as exc:
            broken.append(f"{dotted}: {exc}")
    for rel in sorted(set(_PATH.findall(text))):
        if not (ROOT / rel.rstrip("/")).exists():
            broken.append(f"{rel}: no such file")
    assert not broken, f"docs/{page.name} names what does not exist:\n" + "\n".join(broken)


def test_the_import_graph_in_architecture_md_is_current():
    spec = importlib.util.spec_from_file_location("make_architecture_figure",
                                                  DOCS / "make_architecture_figure.py")
    assert spec and spec.loader
    figure = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figure)
    text = (DOCS / "architecture.md").read_text(encoding="utf-8")
    committed = text.split("<!-- import graph: begin")[1].split("-->", 1)[1]
    committed = committed.split("<!-- import graph: end -->")[0].strip()
    assert committed == figure.mermaid(*figure.import_graph()), (
        "imports between packages changed: regenerate the graph in docs/architecture.md and "
        "docs/architecture.png with docs/make_architecture_figure.py (--mermaid, and without)")


def test_no_references_outside_the_repository():
    """Notes outside the repository and issue numbers mean nothing to a reader of the code."""
    pattern = re.compile(r"DESIGN" r"\.md|\b[Ii]ssue [0-9]")
    hits = []
    for path in source_files():
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        for n, line in enumerate(lines, 1):
            if pattern.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "references that go nowhere:\n" + "\n".join(hits)
