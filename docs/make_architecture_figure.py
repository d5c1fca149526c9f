"""Draw the package import graph of fracmon_ros from its source, so the picture stays true.

Usage (from the repository root)::

    .venv/bin/python docs/make_architecture_figure.py            # writes docs/architecture.png
    .venv/bin/python docs/make_architecture_figure.py --mermaid  # prints the Mermaid block

The units are the top-level parts of the package (``cli``, ``commands``, ``nodes``, ``ros``,
``bagio``, ``paper``, …) and the subpackages of ``fracmon_ros.core``; an arrow ``a → b`` means
some module of ``a`` imports one of ``b`` (an ``import`` statement anywhere in the file, or a
module named in a string and imported by name, as ``cli`` does with its sub-commands).  Imports
of the error modules are left out of the picture: every layer raises its own error types.
Layers are the longest import path down to a unit that imports nothing, so every arrow points
downwards.  ``docs/architecture.md`` embeds the Mermaid text between markers, and
``test/docs/test_docs.py`` checks that it equals what this script prints.
"""

from __future__ import annotations

import argparse
import ast
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "fracmon_ros"
ERROR_UNITS = frozenset({"errors", "core.errors"})
_MODULE_NAME = re.compile(r"fracmon_ros(\.\w+)+")

Edges = dict[str, set[str]]


def module_name(path: Path) -> str:
    """``fracmon_ros/core/networks/tree.py`` → ``fracmon_ros.core.networks.tree``."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def unit_of(module: str) -> str | None:
    """The unit a module belongs to: a core subpackage (``core.networks``) or a top-level part."""
    parts = module.split(".")
    if parts[0] != "fracmon_ros" or parts[1:] in ([], ["core"]):
        return None
    if parts[1] == "core" and len(parts) > 2:
        return "core." + parts[2]
    return parts[1]


def imported_modules(path: Path) -> set[str]:
    """Every fracmon_ros module (or name inside one) the file imports, absolute."""
    package = module_name(path) if path.name == "__init__.py" else module_name(path.parent)
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.add(target)
            found.update(f"{target}.{alias.name}" for alias in node.names)
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and _MODULE_NAME.fullmatch(node.value)):
            found.add(node.value)
    return {name for name in found if name.split(".")[0] == "fracmon_ros"}


def import_graph(package: Path = PACKAGE) -> tuple[set[str], Edges]:
    """Units and the unit-level import edges (self-imports and error modules left out)."""
    units: set[str] = set()
    edges: Edges = defaultdict(set)
    for path in sorted(package.rglob("*.py")):
        source = unit_of(module_name(path))
        if source is None or source in ERROR_UNITS:
            continue
        units.add(source)
        for name in imported_modules(path):
            target = unit_of(name)
            if target and target != source and target not in ERROR_UNITS:
                edges[source].add(target)
    for targets in edges.values():
        units |= targets
    return units, dict(edges)


def layers(units: set[str], edges: Edges) -> dict[str, int]:
    """Longest import path from each unit down to one that imports nothing (0), with the parts
    outside ``core`` placed above the whole core (which imports none of them)."""
    depth: dict[str, int] = {}
    visiting: set[str] = set()

    def visit(unit: str, floor: int) -> int:
        if unit in depth:
            return depth[unit]
        if unit in visiting:
            raise ValueError(f"import cycle through {unit}")
        visiting.add(unit)
        below = max((visit(t, floor) for t in edges.get(unit, ())), default=-1)
        depth[unit] = max(below + 1, 0 if unit.startswith("core.") else floor)
        visiting.discard(unit)
        return depth[unit]

    for unit in sorted(u for u in units if u.startswith("core.")):
        visit(unit, 0)
    floor = 1 + max(depth.values(), default=-1)
    for unit in sorted(units):
        visit(unit, floor)
    return depth


def transitive_reduction(edges: Edges) -> Edges:
    """The edges not implied by a longer path (the graph being acyclic, this is unique)."""
    def reachable(start: str) -> set[str]:
        seen: set[str] = set()
        stack = list(edges.get(start, ()))
        while stack:
            unit = stack.pop()
            if unit not in seen:
                seen.add(unit)
                stack.extend(edges.get(unit, ()))
        return seen

    return {source: {t for t in targets
                     if not any(t in reachable(other) for other in targets - {t})}
            for source, targets in edges.items()}


def ordered_rows(units: set[str], edges: Edges) -> list[list[str]]:
    """Rows from the top layer down, each ordered by barycentre sweeps to keep arrows short."""
    depth = layers(units, edges)
    rows = [sorted(u for u in units if depth[u] == d) for d in range(max(depth.values()), -1, -1)]
    neighbours: dict[str, set[str]] = defaultdict(set)
    for source, targets in edges.items():
        for target in targets:
            neighbours[source].add(target)
            neighbours[target].add(source)
    position = {u: i - (len(row) - 1) / 2 for row in rows for i, u in enumerate(row)}
    for sweep in range(8):
        for row in rows if sweep % 2 == 0 else rows[::-1]:
            row.sort(key=lambda u: (sum(position[n] for n in neighbours[u])
                                    / max(len(neighbours[u]), 1), u))
            position.update({u: i - (len(row) - 1) / 2 for i, u in enumerate(row)})
    return rows


def route(start: tuple[float, float], end: tuple[float, float],
          boxes: list[tuple[float, float]], half_width: float, half_height: float,
          rows_y: list[float]) -> list[tuple[float, float]]:
    """A polyline from ``start`` down to ``end`` that passes every row between them in a gap
    next to, not behind, the boxes (``boxes``: centres, all ``2·half_width`` wide)."""
    (x0, y0), (x1, y1) = start, end
    points = [start]
    for y in rows_y:
        if y1 < y < y0:
            x = x0 + (x1 - x0) * (y0 - y) / (y0 - y1)
            for cx, cy in boxes:
                if cy == y and abs(x - cx) < half_width:
                    x = cx + (half_width if x >= cx else -half_width)
            points += [(x, y + half_height), (x, y - half_height)]
    return points + [end]


def label(unit: str) -> str:
    return unit.replace("core.", "core/")


def mermaid(units: set[str], edges: Edges) -> str:
    """The graph as a Mermaid flowchart, core subpackages grouped."""
    def ident(unit: str) -> str:
        return unit.replace(".", "_")

    lines = ["```mermaid", "flowchart TD"]
    lines += [f'  {ident(u)}["{label(u)}"]' for u in sorted(units) if not u.startswith("core.")]
    lines.append('  subgraph core["fracmon_ros.core (numpy/scipy only)"]')
    lines += [f'    {ident(u)}["{u[5:]}"]' for u in sorted(units) if u.startswith("core.")]
    lines.append("  end")
    lines += [f"  {ident(s)} --> {ident(t)}" for s in sorted(edges) for t in sorted(edges[s])]
    lines.append("```")
    return "\n".join(lines)


def draw(units: set[str], edges: Edges, path: Path) -> Path:
    """Boxes per unit in their layers, arrows for the direct imports that no longer path
    implies (the Mermaid text lists them all); PNG at ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyBboxPatch

    shown = transitive_reduction(edges)
    rows = ordered_rows(units, shown)
    box_w, box_h, gap, row_h = 1.6, 0.42, 0.5, 0.9
    span = max(len(row) for row in rows) * (box_w + gap)
    centre: dict[str, tuple[float, float]] = {}
    for r, row in enumerate(rows):
        x = (span - len(row) * (box_w + gap)) / 2
        for i, unit in enumerate(row):
            centre[unit] = (x + i * (box_w + gap) + (box_w + gap) / 2, -r * row_h)
    fig = Figure(figsize=(span * 0.75, len(rows) * row_h * 0.75 + 0.5))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    core = [centre[u] for u in units if u.startswith("core.")]
    if core:
        xs, ys = [c[0] for c in core], [c[1] for c in core]
        ax.add_patch(FancyBboxPatch((min(xs) - box_w / 2 - 0.15, min(ys) - box_h / 2 - 0.12),
                                    max(xs) - min(xs) + box_w + 0.3,
                                    max(ys) - min(ys) + box_h + 0.45,
                                    boxstyle="round,pad=0.05", fc="#eef3fa", ec="#9db3d1"))
        ax.text(min(xs) - box_w / 2 - 0.1, max(ys) + box_h / 2 + 0.1,
                "fracmon_ros.core (numpy/scipy only)", fontsize=8, color="#44638f", va="bottom")
    rows_y = [-r * row_h for r in range(len(rows))]
    for source in sorted(shown):
        for target in sorted(shown[source]):
            (x0, y0), (x1, y1) = centre[source], centre[target]
            points = route((x0, y0 - box_h / 2), (x1, y1 + box_h / 2), list(centre.values()),
                           box_w / 2 + gap / 4, box_h / 2, rows_y)
            xs = [p[0] for p in points]
            ys = [p[1] for p in points]
            ax.plot(xs[:-1], ys[:-1], color="#777777", lw=0.8, zorder=1)
            ax.annotate("", xy=(xs[-1], ys[-1]), xytext=(xs[-2], ys[-2]), zorder=1,
                        arrowprops={"arrowstyle": "-|>", "color": "#777777", "lw": 0.8,
                                    "shrinkA": 0, "shrinkB": 0})
    for unit in units:
        x, y = centre[unit]
        ax.add_patch(FancyBboxPatch((x - box_w / 2, y - box_h / 2), box_w, box_h,
                                    boxstyle="round,pad=0.02", fc="white", zorder=2,
                                    ec="#44638f" if unit.startswith("core.") else "#333333"))
        ax.text(x, y, label(unit), ha="center", va="center", fontsize=9, zorder=3)
    ax.set_xlim(-0.2, span + 0.2)
    ax.set_ylim(-(len(rows) - 1) * row_h - box_h, box_h + 0.1)
    fig.savefig(path, dpi=110)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mermaid", action="store_true", help="print the Mermaid block instead")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "architecture.png")
    args = parser.parse_args(argv)
    units, edges = import_graph()
    if args.mermaid:
        print(mermaid(units, edges))
    else:
        print(draw(units, edges, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
