"""Orders and alerts of every formation against sample time (``fracmon fleet --bag``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from fracmon_ros.core.fleet.summary import FormationTimeline

from . import plt, save

__all__ = ["plot_fleet_timeline", "share_time_axis"]

_ALERT_COLORS = {1: "tab:orange", 2: "tab:red"}
"""Alert level (WARN, ERROR) → colour of its marker."""


def share_time_axis(timelines: Mapping[str, FormationTimeline]) -> bool:
    """Whether the panels share one time axis: unless the formations' sample-time spans differ
    by more than 3× (a ladder's excitation period is 18× a tree's: on a shared axis the tree's
    whole run would be a sliver at the left)."""
    ends = [max([*tl.times, *(a.time for a in tl.alerts)]) for tl in timelines.values()
            if tl.times or tl.alerts]
    return not ends or min(ends) <= 0 or max(ends) <= 3 * min(ends)


def plot_fleet_timeline(timelines: Mapping[str, FormationTimeline], path: str | Path) -> Path:
    """PNG: one panel per formation (a shared time axis when :func:`share_time_axis`): the
    dominant order of each estimate with its confidence interval shaded, the baseline dashed,
    each alert a vertical line at its detection sample time in its level's colour (dotted:
    preliminary)."""
    names = list(timelines) or [""]
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.2 + 2.0 * len(names)),
                             sharex=share_time_axis(timelines), squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        tl = timelines.get(name)
        ax.set_ylabel(f"{name or '(none)'}\norder", fontsize=9)
        ax.grid(True, alpha=0.3)
        if tl is None:
            ax.text(0.5, 0.5, "no estimates or alerts", transform=ax.transAxes, ha="center")
            continue
        t = np.asarray(tl.times)
        if t.size:
            ax.plot(t, tl.orders, "-o", ms=3, color="C0", label="dominant order")
            low, high = np.asarray(tl.ci_low), np.asarray(tl.ci_high)
            ok = np.isfinite(low) & np.isfinite(high)
            if ok.any():
                ax.fill_between(t, np.where(ok, low, np.nan), np.where(ok, high, np.nan),
                                color="C0", alpha=0.2, label="confidence interval")
        for a in tl.alerts:
            ax.axvline(a.time, color=_ALERT_COLORS.get(a.level, "grey"),
                       ls=":" if a.preliminary else "-", lw=1.2)
            ax.annotate(a.kind, (a.time, 1.0), xycoords=("data", "axes fraction"),
                        fontsize=7, rotation=90, va="top", ha="right")
        if np.isfinite(tl.baseline):
            ax.axhline(tl.baseline, color="k", ls="--", lw=0.8, label="baseline")
        ax.set_title(f"{len(t)} estimates, {tl.detections} alert(s)", fontsize=8, loc="right")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    axes[-1, 0].set_xlabel("sample time (s)")
    fig.suptitle("Fleet timeline: dominant order and alerts per formation "
                 "(orange WARN, red ERROR, dotted preliminary)", fontsize=9)
    return save(fig, path)
