"""Orders and alerts of every formation against sample time (``fracmon fleet --bag``): a panel
per formation for a few, one heat map of formations × time for many."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from fracmon_ros.core.fleet.summary import FormationTimeline, fleet_grid

from . import SAVE_DPI, plt, save

__all__ = ["plot_fleet_timeline", "plot_fleet_heatmap", "plot_fleet", "share_time_axis",
           "HEATMAP_ABOVE"]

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


HEATMAP_ABOVE = 8
"""More formations than this are drawn as one heat map (:func:`plot_fleet_heatmap`), not as a
stack of panels."""


def plot_fleet_heatmap(timelines: Mapping[str, FormationTimeline], path: str | Path,
                       bins: int = 120) -> Path:
    """PNG: one row per formation, worst first (:func:`~fracmon_ros.core.fleet.summary.fleet_grid`),
    one column per time bin, the colour the dominant order's shift from the formation's baseline
    (white: unchanged; grey: no estimate yet); each detection a marker at its sample time (orange
    WARN, black ERROR: visible on either end of the colour scale); beside it, the alerts per
    formation.  Readable at 100 formations: a row is a few pixels high, the labels of the
    healthy rows are thinned out, every formation with an alert is labelled (bold)."""
    grid = fleet_grid(timelines, bins)
    n = len(grid.names)
    height = min(14.0, 2.2 + 0.11 * n)
    fig, (ax, side) = plt.subplots(1, 2, figsize=(11, height), sharey=True, layout="constrained",
                                   gridspec_kw={"width_ratios": [6, 1]})
    finite = np.abs(grid.shift[np.isfinite(grid.shift)])
    span = max(float(finite.max()) if finite.size else 0.0, 1 / 6)
    cmap = plt.get_cmap("RdBu_r").with_extremes(bad="0.85")
    image = ax.imshow(np.ma.masked_invalid(grid.shift), aspect="auto", cmap=cmap,
                      vmin=-span, vmax=span, interpolation="nearest",
                      extent=(grid.edges[0], grid.edges[-1], n - 0.5, -0.5))
    alerted = [i for i, a in enumerate(grid.alerts) if a]
    for i in alerted:
        for t, level, _ in grid.alerts[i]:
            ax.plot(t, i, marker="v", ms=6 if n > 40 else 8, mec="white", mew=0.8,
                    color=_ALERT_COLORS.get(level, "grey") if level < 2 else "black",
                    ls="none")
    step = max(1, int(np.ceil(n / 40)))
    ticks = sorted(set(alerted) | set(range(0, n, step)))
    ax.set_yticks(ticks, [grid.names[i] for i in ticks], fontsize=7 if n > 40 else 8)
    for label, i in zip(ax.get_yticklabels(), ticks, strict=True):
        if grid.alerts[i]:
            label.set_fontweight("bold")
    ax.set_xlabel("sample time (s)")
    ax.set_ylabel(f"formation ({n}, worst first)")
    bar = fig.colorbar(image, ax=[ax, side], orientation="horizontal", fraction=0.025,
                       pad=0.06, aspect=60)
    bar.set_label("dominant order − baseline")
    # beside the map: each formation's detections and its last order
    counts = np.array([len(a) for a in grid.alerts])
    side.barh(np.arange(n), counts, color=["tab:red" if c else "0.8" for c in counts],
              height=0.8)
    side.set_xlabel("alerts")
    side.set_xlim(0, max(1, int(counts.max(initial=0))) + 0.5)
    side.tick_params(axis="y", left=False)
    side.xaxis.get_major_locator().set_params(integer=True)
    ok = n - len(alerted)
    fig.suptitle(f"Fleet: {n} formations, {len(alerted)} with alerts, {ok} without — "
                 f"order shift from baseline per time bin; ▼ detection (orange WARN, black ERROR)",
                 fontsize=9)
    fig.savefig(path, dpi=SAVE_DPI)  # the colour bar spans both axes: no tight_layout
    plt.close(fig)
    return Path(path)


def plot_fleet(timelines: Mapping[str, FormationTimeline], path: str | Path) -> Path:
    """:func:`plot_fleet_timeline` for up to HEATMAP_ABOVE formations, else
    :func:`plot_fleet_heatmap`."""
    if len(timelines) > HEATMAP_ABOVE:
        return plot_fleet_heatmap(timelines, path)
    return plot_fleet_timeline(timelines, path)
