"""Figures (PNG) of the commands, the report and the walker study — the package's only drawing
code and the only place that selects matplotlib's backend (Agg: files, no display), before
pyplot is first imported.  The science in :mod:`fracmon_ros.core` never imports matplotlib.

:mod:`.bode` (network and identified model), :mod:`.spectrum` (local order across the band),
:mod:`.roc` (detection against SNR), :mod:`.walker` (the walker study).
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["plt", "save", "SAVE_DPI"]

SAVE_DPI = 120
"""Resolution of the PNGs :func:`save` writes."""


def save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Lay ``fig`` out, write it to ``path`` as PNG and close it; returns the path."""
    out = Path(path)
    fig.tight_layout()
    fig.savefig(out, dpi=SAVE_DPI)
    plt.close(fig)
    return out
