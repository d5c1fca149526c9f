"""The public API of fracmon_ros/core documents itself in numpydoc sections.

Every public (no leading underscore; listed in ``__all__`` where the module has one) function,
class and public method of a class in ``fracmon_ros/core`` has a docstring; one that takes
parameters (other than ``self``/``cls``) has a ``Parameters`` section, one that returns or
yields a value has a ``Returns`` or ``Yields`` section, and a class whose constructor takes
parameters or that declares fields (a dataclass or ``NamedTuple`` record) has a ``Parameters``
or an ``Attributes`` section (in its own docstring or its ``__init__``'s).  Properties are
documented like attributes: a summary, no sections required (a setter by its getter).  The
check reads the source (``ast``), so it needs no imports and names the file and line of what
is missing.  Modules in :data:`NOT_YET_DONE` are still to be done; that list only shrinks.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "fracmon_ros" / "core"

NOT_YET_DONE: frozenset[str] = frozenset()
"""Modules whose public API still lacks sections (none left).  The list only shrinks: a module
that is complete must leave it (test_the_not_yet_done_list_is_current)."""


def has_section(doc: str, title: str) -> bool:
    """``title`` underlined by dashes on the next line, numpydoc style."""
    return re.search(rf"^\s*{title}\n\s*-{{3,}}\s*$", doc, re.M) is not None


def parameters(fn: ast.FunctionDef) -> list[str]:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return [n for n in names if n not in ("self", "cls")]


def returns_value(fn: ast.FunctionDef) -> bool:
    """Annotated as returning something other than None, or (unannotated) a ``return x`` or
    ``yield`` in its own body."""
    if fn.returns is not None:
        return ast.unparse(fn.returns).strip("'\"") not in ("None", "NoReturn")
    stack: list[ast.AST] = list(fn.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def is_property(fn: ast.FunctionDef) -> bool:
    names = [ast.unparse(d) for d in fn.decorator_list]
    return any(n in ("property", "functools.cached_property", "cached_property") for n in names)


def is_setter(fn: ast.FunctionDef) -> bool:
    return any(ast.unparse(d).endswith((".setter", ".deleter")) for d in fn.decorator_list)


def function_gaps(fn: ast.FunctionDef, where: str) -> list[str]:
    if is_setter(fn):  # documented by its property's getter
        return []
    doc = ast.get_docstring(fn) or ""
    if not doc:
        return [f"{where}: no docstring"]
    if is_property(fn):
        return []
    gaps = []
    if parameters(fn) and not has_section(doc, "Parameters"):
        gaps.append(f"{where}: takes parameters, no Parameters section")
    if returns_value(fn) and not (has_section(doc, "Returns") or has_section(doc, "Yields")):
        gaps.append(f"{where}: returns a value, no Returns section")
    return gaps


def class_gaps(cls: ast.ClassDef, where: str) -> list[str]:
    doc = ast.get_docstring(cls) or ""
    gaps = [] if doc else [f"{where}: no docstring"]
    init = next((m for m in cls.body if isinstance(m, ast.FunctionDef) and m.name == "__init__"),
                None)
    fields = [s for s in cls.body if isinstance(s, ast.AnnAssign)
              and "ClassVar" not in ast.unparse(s.annotation)]
    documented = (has_section(doc, "Parameters") or has_section(doc, "Attributes")
                  or (init is not None and has_section(ast.get_docstring(init) or "",
                                                       "Parameters")))
    if ((init is not None and parameters(init)) or fields) and not documented:
        gaps.append(f"{where}: has fields or constructor parameters, no Parameters or "
                    "Attributes section")
    for member in cls.body:
        if isinstance(member, ast.FunctionDef) and not member.name.startswith("_"):
            gaps += function_gaps(member, f"{where}.{member.name}")
    return gaps


def exported(tree: ast.Module) -> set[str] | None:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__"
                                                for t in node.targets):
            return {e.value for e in node.value.elts if isinstance(e, ast.Constant)}
    return None


def gaps_in(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = exported(tree)
    out = []
    for node in tree.body:
        if not isinstance(node, (ast.FunctionDef, ast.ClassDef)) or node.name.startswith("_"):
            continue
        if names is not None and node.name not in names:
            continue
        where = f"{path.relative_to(ROOT)}:{node.lineno} {node.name}"
        out += (function_gaps(node, where) if isinstance(node, ast.FunctionDef)
                else class_gaps(node, where))
    return out


def test_the_check_sees_a_missing_section():
    bare = ast.parse('def f(x: int) -> int:\n    """Summary."""\n    return x\n').body[0]
    assert len(function_gaps(bare, "f")) == 2
    good = ast.parse('def f(x: int) -> int:\n    """Summary.\n\n    Parameters\n    ----------\n'
                     '    x\n        A number.\n\n    Returns\n    -------\n    int\n    """\n'
                     '    return x\n').body[0]
    assert function_gaps(good, "f") == []
    record = ast.parse('class R:\n    """Summary."""\n\n    x: int\n').body[0]
    assert len(class_gaps(record, "R")) == 1


def core_files() -> list[Path]:
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 40
    return files


def test_the_public_core_api_has_numpydoc_sections():
    gaps = [g for path in core_files() if path.relative_to(CORE).as_posix() not in NOT_YET_DONE
            for g in gaps_in(path)]
    assert not gaps, f"{len(gaps)} docstrings without numpydoc sections:\n" + "\n".join(gaps)


def test_the_not_yet_done_list_is_current():
    present = {p.relative_to(CORE).as_posix() for p in core_files()}
    assert NOT_YET_DONE <= present, f"not in core: {sorted(NOT_YET_DONE - present)}"
    done = sorted(name for name in NOT_YET_DONE if not gaps_in(CORE / name))
    assert not done, f"complete now, take them off NOT_YET_DONE: {done}"
