"""The report's plumbing: Markdown fragments, captioned PNG figures, progress on the terminal.

Every part (``ch3-bode``, ``ch4-tree`` …) writes one Markdown fragment ``DIR/parts/NAME.md``, its
numbers ``DIR/parts/NAME.json`` and its figures ``DIR/figures/NAME-*.png``; ``DIR/report.md`` is
reassembled from the fragments present, in the canonical part order, after every run — so
``--only NAME`` regenerates one part and keeps the others.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.figures import plt

__all__ = ["Part", "part", "registered_parts", "PartWriter", "Progress", "assemble_report", "fmt",
           "plt"]

FIGURE_DPI = 110


@dataclass(frozen=True)
class Part:
    """One regenerable part of the report."""

    name: str
    chapter: str
    title: str
    build: Callable[[PartWriter], None]


_REGISTRY: list[Part] = []


def part(name: str, title: str) -> Callable[[Callable[[PartWriter], None]],
                                            Callable[[PartWriter], None]]:
    """Register the decorated ``build(out)`` as the report part ``name`` (``chN-…``, chapter N).

    The report shows the parts by chapter, in the order they are defined in their module.
    """
    chapter = name.split("-", 1)[0].removeprefix("ch")
    if not chapter.isdigit():
        raise ConfigurationError(f"part name {name!r} does not start with 'ch<chapter>-'")

    def register(build: Callable[[PartWriter], None]) -> Callable[[PartWriter], None]:
        entry = Part(name, chapter, title, build)
        names = [p.name for p in _REGISTRY]
        if name in names:            # a reloaded module replaces its parts in place
            _REGISTRY[names.index(name)] = entry
        else:
            _REGISTRY.append(entry)
        return build

    return register


def registered_parts() -> tuple[Part, ...]:
    """Every registered part, by chapter, then in definition order."""
    return tuple(sorted(_REGISTRY, key=lambda p: int(p.chapter)))


def fmt(value: float, digits: int = 4) -> str:
    """A number for a table: ``g`` format, ``∞``/``—`` for inf/nan."""
    if value is None:
        return "—"
    value = float(value)
    if math.isnan(value):
        return "—"
    if math.isinf(value):
        return "∞" if value > 0 else "−∞"
    return f"{value:.{digits}g}"


class Progress:
    """Progress lines on ``stream`` (stderr): which part, how far inside it, how long it took."""

    def __init__(self, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._index = 0
        self._total = 0
        self._name = ""
        self._last_step = 0.0
        self._open_line = False

    def _write(self, text: str, end: str = "\n") -> None:
        if not self.enabled:
            return
        if self._open_line and end == "\n":
            self.stream.write("\r\033[K" if self._tty else "")
        self.stream.write(text + end)
        self.stream.flush()
        self._open_line = end != "\n"

    def start(self, index: int, total: int, part: Part) -> None:
        """A part begins."""
        self._index, self._total, self._name = index, total, part.name
        self._write(f"[{index:2d}/{total}] {part.name:<16} {part.title}")

    def step(self, done: int, total: int, label: str = "") -> None:
        """Inside a part: ``done`` of ``total`` sub-steps (printed at most a few times a second
        when not on a terminal)."""
        now = time.perf_counter()
        text = f"        {self._name} {done}/{total} {label}".rstrip()
        if self._tty:
            if self.enabled:
                self.stream.write("\r\033[K" + text)
                self.stream.flush()
                self._open_line = True
        elif done == total or now - self._last_step > 2.0:
            self._write(text)
        self._last_step = now

    def done(self, seconds: float, figures: int) -> None:
        """A part ends."""
        self._write(f"        {self._name} done in {seconds:.1f} s ({figures} figures)")

    def message(self, text: str) -> None:
        """A free-form line."""
        self._write(text)


@dataclass
class _Figure:
    file: str
    caption: str


class PartWriter:
    """Collects one part's Markdown, figures and numbers; :meth:`save` writes them to disk."""

    def __init__(self, out_dir: Path, part: Part, progress: Progress | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.part = part
        self.progress = progress or Progress(enabled=False)
        self.lines: list[str] = []
        self.figures: list[_Figure] = []
        self.numbers: dict = {}
        self.seconds = 0.0
        (self.out_dir / "figures").mkdir(parents=True, exist_ok=True)
        (self.out_dir / "parts").mkdir(parents=True, exist_ok=True)

    # --- content -------------------------------------------------------------------------------
    def heading(self, text: str, level: int = 3) -> None:
        """A sub-heading inside the part (the part's own heading is added by :meth:`markdown`)."""
        self.lines += ["", "#" * level + " " + text, ""]

    def paragraph(self, text: str) -> None:
        """A paragraph of Markdown text."""
        self.lines += ["", text.strip(), ""]

    def table(self, headers: Sequence[str], rows: Sequence[Sequence[object]],
              caption: str | None = None) -> None:
        """A Markdown table (cells are converted with ``str``; ``|`` is escaped)."""
        def cell(x: object) -> str:
            return str(x).replace("|", "\\|").replace("\n", " ")

        if caption:
            self.lines += ["", f"*{caption.strip()}*"]
        self.lines += ["", "| " + " | ".join(cell(h) for h in headers) + " |",
                       "|" + "|".join("---" for _ in headers) + "|"]
        self.lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
        self.lines.append("")

    def figure(self, fig: plt.Figure, stem: str, caption: str) -> Path:
        """Lay ``fig`` out tightly, save it as ``figures/PART-STEM.png`` (then close it) with its
        caption."""
        if not caption.strip():
            raise ConfigurationError(f"figure {stem!r} of part {self.part.name} needs a caption")
        name = f"{self.part.name}-{stem}.png"
        path = self.out_dir / "figures" / name
        fig.tight_layout()
        fig.savefig(path, dpi=FIGURE_DPI)
        plt.close(fig)
        self._caption(name, caption)
        return path

    def figure_file(self, draw: Callable[[Path], object], stem: str, caption: str) -> Path:
        """Like :meth:`figure` for a plotting function that writes its own PNG to a path (the
        figures' ``plot_roc``, ``plot_order_spectrum``)."""
        if not caption.strip():
            raise ConfigurationError(f"figure {stem!r} of part {self.part.name} needs a caption")
        name = f"{self.part.name}-{stem}.png"
        path = self.out_dir / "figures" / name
        draw(path)
        self._caption(name, caption)
        return path

    def _caption(self, name: str, caption: str) -> None:
        number = len(self.figures) + 1
        self.figures.append(_Figure(f"figures/{name}", caption.strip()))
        label = f"Figure {self.part.name}.{number}"
        self.lines += ["", f"![{label}](figures/{name})", "",
                       f"**{label}.** {caption.strip()}", ""]

    def step(self, done: int, total: int, label: str = "") -> None:
        """Report progress inside the part."""
        self.progress.step(done, total, label)

    # --- output --------------------------------------------------------------------------------
    def markdown(self) -> str:
        """The part's Markdown fragment, headed by its title and regeneration command."""
        head = [f"## {self.part.title}", "",
                f"<a id=\"{self.part.name}\"></a>Part `{self.part.name}` — regenerate with "
                f"`fracmon paper --out DIR --only {self.part.name}` ({self.seconds:.1f} s)."]
        body = "\n".join(self.lines)
        while "\n\n\n" in body:
            body = body.replace("\n\n\n", "\n\n")
        return "\n".join(head) + "\n" + body.rstrip() + "\n"

    def save(self) -> None:
        """Write ``parts/NAME.md`` and ``parts/NAME.json``."""
        parts = self.out_dir / "parts"
        (parts / f"{self.part.name}.md").write_text(self.markdown(), encoding="utf-8")
        payload = {"part": self.part.name, "title": self.part.title, "seconds": self.seconds,
                   "figures": [f.__dict__ for f in self.figures],
                   "numbers": _jsonable(self.numbers)}
        (parts / f"{self.part.name}.json").write_text(json.dumps(payload, indent=1),
                                                      encoding="utf-8")


def _jsonable(obj: object) -> object:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else str(v)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


CHAPTER_TITLES = {
    "3": "Chapter 3 — the coverage formation (binary tree)",
    "4": "Chapter 4 — identification of the fractional order",
    "5": "Chapter 5 — large and infinite networks",
}


def assemble_report(out_dir: Path, parts: Sequence[Part], preamble: str) -> Path:
    """Write ``report.md`` from the part fragments present in ``out_dir/parts``."""
    out_dir = Path(out_dir)
    present = [p for p in parts if (out_dir / "parts" / f"{p.name}.md").exists()]
    lines = ["# Reproducing Leyden (2018), chapters 3–5, with fracmon_ros", "", preamble.strip(),
             ""]
    if present:
        lines += ["| part | section | figures | time (s) |", "|---|---|---|---|"]
        for p in present:
            meta_path = out_dir / "parts" / f"{p.name}.json"
            meta = json.loads(meta_path.read_text(encoding="utf-8")) if meta_path.exists() else {}
            lines.append(f"| [`{p.name}`](#{p.name}) | {p.title} | {len(meta.get('figures', []))}"
                         f" | {meta.get('seconds', float('nan')):.1f} |")
        lines.append("")
    missing = [p.name for p in parts if p not in present]
    if missing:
        lines += [f"Not generated yet: {', '.join(f'`{m}`' for m in missing)}.", ""]
    chapter = None
    for p in present:
        if p.chapter != chapter:
            chapter = p.chapter
            lines += ["", f"# {CHAPTER_TITLES.get(chapter, 'Chapter ' + chapter)}", ""]
        lines.append((out_dir / "parts" / f"{p.name}.md").read_text(encoding="utf-8"))
    path = out_dir / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path


@dataclass
class BodeAxes:
    """A magnitude (dB) over phase (degrees) pair of axes sharing a log frequency axis."""

    fig: plt.Figure
    mag: plt.Axes
    phase: plt.Axes
    extra: dict = field(default_factory=dict)


def bode_grid(columns: int = 1, figsize: tuple[float, float] = (7.5, 6.0),
              lower_label: str = "phase (deg)", sharex: bool | str = True,
              title: str = "",
              height_ratios: Sequence[float] | None = None) -> tuple[plt.Figure, np.ndarray]:
    """A grid of axes, ``columns`` wide: magnitude (dB) over ``lower_label``, then any further
    rows ``height_ratios`` asks for (default: none); log frequency axes with grids, y labels of the
    first two rows on the left column and ω on the bottom row."""
    rows = 2 if height_ratios is None else len(height_ratios)
    fig, axes = plt.subplots(rows, columns, sharex=sharex, figsize=figsize, squeeze=False,
                             height_ratios=height_ratios)
    for ax in axes.flat:
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].set_ylabel("|G| (dB re 1 m/N)")
    axes[1, 0].set_ylabel(lower_label)
    for ax in axes[-1]:
        ax.set_xlabel("ω (rad/s)")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig, axes


def bode_axes(title: str = "", figsize: tuple[float, float] = (7.5, 6.0),
              phase_ylim: tuple[float, float] | None = None) -> BodeAxes:
    """Two stacked axes for a Bode plot (:func:`bode_grid` with one column)."""
    fig, axes = bode_grid(1, figsize, title=title)
    if phase_ylim is not None:
        axes[1, 0].set_ylim(*phase_ylim)
    return BodeAxes(fig, axes[0, 0], axes[1, 0])


def db(g: np.ndarray) -> np.ndarray:
    """``20 log10 |g|``."""
    return 20.0 * np.log10(np.abs(g))


def phase_deg(g: np.ndarray) -> np.ndarray:
    """Phase in degrees, unwrapped along the array."""
    return np.degrees(np.unwrap(np.angle(g)))


__all__ += ["BodeAxes", "bode_axes", "bode_grid", "db", "phase_deg", "CHAPTER_TITLES"]
