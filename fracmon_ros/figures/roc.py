"""Detection against SNR of the ROC study (:mod:`fracmon_ros.core.diagnosis.roc`)."""

from __future__ import annotations

from pathlib import Path

from fracmon_ros.core.diagnosis.roc import RocTable

from . import plt, save

__all__ = ["plot_roc"]


def plot_roc(table: RocTable, path: str | Path) -> Path:
    """PNG: P(detect within two estimates) against SNR, one panel per component, one line per
    factor; the healthy false-alarm rate dashed black."""
    comps = table.components()
    snrs = table.snrs()
    fig, axes = plt.subplots(1, max(1, len(comps)), figsize=(5 * max(1, len(comps)), 3.8),
                             sharey=True, squeeze=False)
    fa = [table.false_alarm(s).detection_within_two for s in snrs]
    for ax, comp in zip(axes[0], comps or [""], strict=False):
        rows = [r for r in table.rows if r.component == comp]
        for i, f in enumerate(sorted({r.factor for r in rows}, reverse=True)):
            pts = sorted((r.snr_db, r.detection_within_two) for r in rows if r.factor == f)
            ax.plot(*zip(*pts, strict=True), "-o", ms=4, color=f"C{i}", label=f"×{f:g}")
        ax.plot(snrs, fa, "k--", label="false alarm (healthy)")
        ax.set_title(comp, fontsize=9)
        ax.set_xlabel("SNR (dB)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("P(detect within two estimates)")
    axes[0][-1].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"{table.settings.get('trials', '')} trials per point, design false alarm "
                 f"{table.settings.get('false_alarm_design', '')} per estimate", fontsize=9)
    return save(fig, path)
