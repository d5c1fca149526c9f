"""The local order across the band (:mod:`fracmon_ros.core.identification.order_spectrum`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from fracmon_ros.core.errors import InputDataError
from fracmon_ros.core.identification.order_spectrum import OrderSpectrum

from . import plt, save

__all__ = ["plot_order_spectrum"]


def plot_order_spectrum(spectra: Sequence[tuple[str, OrderSpectrum]], path: str | Path,
                        title: str = "", reference_order: float | None = 0.5) -> Path:
    """Write a PNG of the local orders (phase: solid with ±1σ band, slope: dashed) of each
    ``(label, spectrum)``; ``reference_order`` draws a dotted line (e.g. the healthy ½)."""
    if not spectra:
        raise InputDataError("nothing to plot: give at least one (label, spectrum)")
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (label, sp) in enumerate(spectra):
        color = f"C{i % 10}"
        ax.semilogx(sp.frequencies, sp.phase_order, "-o", ms=3, color=color,
                    label=f"{label}: −∠G/90°")
        if np.all(np.isfinite(sp.phase_order_std)):
            ax.fill_between(sp.frequencies, sp.phase_order - sp.phase_order_std,
                            sp.phase_order + sp.phase_order_std, color=color, alpha=0.2)
        ax.semilogx(sp.frequencies, sp.slope_order, "--", color=color,
                    label=f"{label}: −slope/(20 dB/dec)")
    if reference_order is not None:
        ax.axhline(reference_order, color="0.5", ls=":", lw=1)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("local order")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return save(fig, path)
