"""Bode plot of a network's exact response, or of measured points, against the identified
fractional model."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fracmon_ros.core.identification.fit import FitResult
from fracmon_ros.core.identification.formatting import format_transfer_function

from . import plt, save

__all__ = ["plot_bode"]


def plot_bode(fit: FitResult, w: np.ndarray, response: np.ndarray | None, label: str,
              path: str | Path) -> Path:
    """PNG: magnitude and phase of the network (``response`` at ``w``, rad/s; None: measured
    data, no exact response), of the model ``fit`` on the same frequencies and the points it was
    fitted to; titled ``label``."""
    model = fit.evaluate(w)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    if response is not None:
        ax_m.semilogx(w, 20 * np.log10(np.abs(response)), label="network")
        ax_p.semilogx(w, np.degrees(np.angle(response)))
    ax_m.semilogx(w, 20 * np.log10(np.abs(model)), "--", label="identified model")
    ax_m.semilogx(fit.frequencies, 20 * np.log10(np.abs(fit.response)), "o", ms=3,
                  label="fitted points")
    ax_m.set_ylabel("|G| (dB re 1 m/N)")
    ax_m.legend()
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.semilogx(w, np.degrees(np.angle(model)), "--")
    ax_p.semilogx(fit.frequencies, np.degrees(np.angle(fit.response)), "o", ms=3)
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("ω (rad/s)")
    ax_p.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"{label}\n{format_transfer_function(fit)}   J = {fit.J:.4f}", fontsize=9)
    return save(fig, path)
