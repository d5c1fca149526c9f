"""Detection probability and false-alarm rate against SNR and damage severity (``fracmon roc``).

Set-up per SNR (all in the frequency-domain noise model of
:mod:`~fracmon_ros.core.identification.uncertainty`,
per-line 1-σ from :func:`~fracmon_ros.core.identification.uncertainty.line_noise_std`):

1. **Baseline.**  A healthy measurement averaged over ``baseline_periods`` periods (per-line
   noise ``σ/sqrt(baseline_periods)``) is identified (grid fit, continuous order) and its orders
   get parametric-bootstrap standard errors (:func:`order_confidence`, ``n_boot``).
2. **Trials.**  A trial is two consecutive excitation periods, i.e. two independent noisy
   estimates of the same network.  Each estimate is tested against the baseline with
   :func:`~fracmon_ros.core.identification.uncertainty.shift_test` at the design false-alarm
   probability
   ``false_alarm`` per estimate.  Reported per cell: the fraction of first estimates flagged
   (``detection`` — for the healthy network that is the false-alarm rate) and the fraction of
   trials with either estimate flagged (``detection_within_two``).
3. **Damage.**  The same for one component (default the first spring and the first damper) at
   each factor.

Estimates use the fast warm-started refits of :mod:`~fracmon_ros.core.identification.uncertainty`,
started
from the noise-free fit of the same network: equal to the full multi-start fit at these noise
levels (checked in ``test/core/identification/test_uncertainty.py``) at about 1/30 of its cost.
The binomial
standard error of a rate ``p`` from ``n`` trials is ``sqrt(p(1−p)/n)``; a rate of 0 in ``n``
trials bounds the true rate below ``3/n`` at 95 % confidence (rule of three).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.identification.continuous import fit_continuous_orders
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.identification.uncertainty import (
    REFERENCE_SAMPLES_PER_PERIOD,
    GridRefit,
    add_line_noise,
    line_noise_std,
    order_confidence,
    shift_test,
)
from fracmon_ros.core.networks.ladder import LadderSpec
from fracmon_ros.core.networks.model import network_model
from fracmon_ros.core.networks.tree import TreeSpec

__all__ = ["RocRow", "RocTable", "roc_table", "DEFAULT_SNRS", "DEFAULT_FACTORS"]

DEFAULT_SNRS = (20.0, 30.0, 40.0, 50.0, 60.0)
DEFAULT_FACTORS = (0.99, 0.98, 0.95, 0.9, 0.7, 0.5, 0.3, 0.1)
"""Severities: with the processing gain of a 15470-sample period (about 28 dB for 25 lines) every
factor ≤ 0.9 of the first spring or damper is detected at 20 dB already; the transition lies
between 0.99 and 0.95."""


@dataclass(frozen=True)
class RocRow:
    """One cell of the table.

    Attributes
    ----------
    component
        The changed component (``"healthy"``, factor 1, for the false alarms).
    factor
        Its factor.
    snr_db
        Time-domain SNR (dB).
    line_std
        Per-line noise 1-σ at that SNR.
    trials
        Trials run.
    detection
        Fraction of single estimates the shift test calls shifted.
    detection_within_two
        Fraction detected by one of two consecutive estimates.
    by_statistic
        Detection rate per statistic of the shift test.
    """

    component: str
    factor: float
    snr_db: float
    line_std: float
    trials: int
    detection: float
    detection_within_two: float
    by_statistic: dict[str, float]

    def as_dict(self) -> dict:
        """Plain-Python description.

        Returns
        -------
        dict
        """
        return {"component": self.component, "factor": self.factor, "snr_db": self.snr_db,
                "line_std": self.line_std, "trials": self.trials, "detection": self.detection,
                "detection_within_two": self.detection_within_two,
                "by_statistic": dict(self.by_statistic)}


@dataclass
class RocTable:
    """All cells, and the settings they were computed with.

    Attributes
    ----------
    rows
        The cells.
    settings
        The settings (network, lines, band, trials, design rates, noise model, …).
    """

    rows: list[RocRow]
    settings: dict = field(default_factory=dict)

    def false_alarm(self, snr_db: float) -> RocRow:
        """The false-alarm (healthy) row at ``snr_db``.

        Parameters
        ----------
        snr_db
            The SNR (dB).

        Returns
        -------
        RocRow

        Raises
        ------
        ConfigurationError
            No healthy row at that SNR.
        """
        for r in self.rows:
            if r.component == "healthy" and r.snr_db == snr_db:
                return r
        raise ConfigurationError(f"no healthy row at {snr_db} dB")

    def components(self) -> list[str]:
        """The changed components, in order of first appearance.

        Returns
        -------
        list of str
        """
        return list(dict.fromkeys(r.component for r in self.rows if r.component != "healthy"))

    def snrs(self) -> list[float]:
        """The SNRs of the table, increasing.

        Returns
        -------
        list of float
        """
        return sorted({r.snr_db for r in self.rows})

    def as_dict(self) -> dict:
        """Plain-Python description (settings and rows).

        Returns
        -------
        dict
        """
        return {"settings": dict(self.settings), "rows": [r.as_dict() for r in self.rows]}

    def to_markdown(self) -> str:
        """The table in Markdown.

        One table per component: rows = factor, columns = SNR, cells = P(detect within two
        estimates) with the single-estimate rate in parentheses; a false-alarm row first.

        Returns
        -------
        str
        """
        snrs = self.snrs()
        head = "| factor | " + " | ".join(f"{s:g} dB" for s in snrs) + " |"
        rule = "|---|" + "---:|" * len(snrs)
        lines = ["Per-line noise 1-σ: " + ", ".join(
            f"{self.false_alarm(s).line_std:.2g} at {s:g} dB" for s in snrs) + ".", ""]
        fa = "| false alarm (healthy) | " + " | ".join(
            _cell(self.false_alarm(s)) for s in snrs) + " |"
        for comp in self.components():
            lines += [f"**{comp}** — detection within two estimates (single estimate)", "",
                      head, rule, fa]
            rows = sorted((r for r in self.rows if r.component == comp),
                          key=lambda r: (-r.factor, r.snr_db))
            for f in dict.fromkeys(r.factor for r in rows):
                cells = {r.snr_db: r for r in rows if r.factor == f}
                lines.append(f"| ×{f:g} | " + " | ".join(
                    _cell(cells[s]) if s in cells else "" for s in snrs) + " |")
            lines.append("")
        return "\n".join(lines)


def _cell(r: RocRow) -> str:
    return f"{r.detection_within_two:.3f} ({r.detection:.3f})"


class _Estimator:
    """Fast point estimates (grid + one-term continuous order) near one network condition."""

    def __init__(self, w: np.ndarray, g: np.ndarray, sigma: np.ndarray) -> None:
        self.w, self.sigma = w, sigma
        fit = fit_fractional_model(w, g)
        self.refit = GridRefit(w, orders=fit.orders)
        self.theta0 = self.refit.theta_from_fit(fit)
        # uniform weights, as order_confidence's default (comparable across estimates)
        self.one = fit_continuous_orders(w, g, grid_fit=fit, terms=(1,)).model(1)

    def __call__(self, g: np.ndarray) -> dict[str, float]:
        est = self.refit.refit(g, self.theta0)
        cont = fit_continuous_orders(self.w, g, terms=(1,), initial=[self.one]).single_order
        return {"dominant_order": est.dominant_order, "mean_order": est.mean_order,
                "continuous_order": cont}


def roc_table(spec: TreeSpec | LadderSpec | None = None, w: np.ndarray | None = None,
              snr_db: Sequence[float] = DEFAULT_SNRS, factors: Sequence[float] = DEFAULT_FACTORS,
              components: Sequence[str] = ("spring:1:1", "damper:1:1"), trials: int = 100,
              false_alarm: float = 1e-4, baseline_miss: float = 0.01, n_boot: int = 100,
              baseline_periods: int = 4,
              samples_per_period: int = REFERENCE_SAMPLES_PER_PERIOD, periods: int = 1,
              statistics: Sequence[str] = ("dominant", "mean", "continuous"),
              rng: np.random.Generator | int | None = 0,
              progress: Callable[[str], None] | None = None) -> RocTable:
    """Detection and false-alarm rates on a grid of SNR × factor (see the module docstring).

    Parameters
    ----------
    spec
        The network; None: the 7-layer tree.
    w
        The lines (rad/s); None: its 25 reference lines 10^−0.8 … 10^1.6 rad/s.
    snr_db
        Time-domain SNRs (dB).
    factors
        Damage factors (finite, ≥ 0, not 1).
    components
        The components changed.
    trials
        Trials per cell, ≥ 1.
    false_alarm, baseline_miss
        Design rates of the shift test
        (:func:`~fracmon_ros.core.identification.uncertainty.shift_test`).
    n_boot
        Bootstrap replicates of the baseline's confidence.
    baseline_periods
        Periods averaged into the baseline, ≥ 1.
    samples_per_period, periods
        Of one estimate (they set the per-line noise, :func:`line_noise_std`).
    statistics
        The shift test's statistics.
    rng
        Generator or seed.
    progress
        Called with one line per cell.

    Returns
    -------
    RocTable

    Raises
    ------
    ConfigurationError
        ``trials`` or ``baseline_periods`` < 1, or a factor out of range.
    """
    spec = TreeSpec(7) if spec is None else spec
    w = 10 ** np.linspace(-0.8, 1.6, 25) if w is None else np.sort(np.asarray(w, float))
    if int(trials) < 1:
        raise ConfigurationError(f"trials {trials} must be ≥ 1")
    if int(baseline_periods) < 1:
        raise ConfigurationError(f"baseline_periods {baseline_periods} must be ≥ 1")
    for f in factors:
        if not 0 <= float(f) < np.inf or float(f) == 1.0:
            raise ConfigurationError(f"factor {f}: must be finite, ≥ 0 and not 1")
    model = network_model(spec)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    g0 = model.compliance(w, ())
    rows: list[RocRow] = []
    for snr in snr_db:
        sigma = line_noise_std(snr, w.size, samples_per_period, periods)
        gb = np.mean([add_line_noise(g0, sigma, sigma, gen) for _ in range(baseline_periods)],
                     axis=0)
        sb = sigma / np.sqrt(baseline_periods)
        baseline = order_confidence(w, gb, sb, sb, n_boot=n_boot, rng=gen)
        # one estimate (one period) is sqrt(baseline_periods) times noisier than the baseline
        single = {"mean_std": baseline.mean_std * np.sqrt(baseline_periods),
                  "continuous_std": baseline.continuous_std * np.sqrt(baseline_periods)}
        cases = [("healthy", 1.0)] + [(c, float(f)) for c in components for f in factors]
        for comp, factor in cases:
            dmg = () if comp == "healthy" else (f"{comp}={factor:g}",)
            g = g0 if comp == "healthy" else model.compliance(w, dmg)
            est = _Estimator(w, g, sigma)
            first = np.zeros(trials, bool)
            either = np.zeros(trials, bool)
            per_stat = {s: 0 for s in statistics}
            for t in range(trials):
                d1 = shift_test(baseline, est(add_line_noise(g, sigma, sigma, gen)) | single,
                                false_alarm, baseline_miss, statistics)
                d2 = shift_test(baseline, est(add_line_noise(g, sigma, sigma, gen)) | single,
                                false_alarm, baseline_miss, statistics)
                first[t] = d1.shifted
                either[t] = d1.shifted or d2.shifted
                for s in statistics:
                    per_stat[s] += bool(d1.statistics[s]["shifted"])
            rows.append(RocRow(comp, factor, float(snr), float(sigma[0]), int(trials),
                               float(first.mean()), float(either.mean()),
                               {s: per_stat[s] / trials for s in statistics}))
            if progress is not None:
                progress(f"{snr:g} dB {comp} ×{factor:g}: detection {first.mean():.3f}, "
                         f"within two {either.mean():.3f}")
    settings = {"network": repr(spec), "lines": int(w.size), "band": [float(w[0]), float(w[-1])],
                "trials": int(trials), "false_alarm_design": float(false_alarm),
                "baseline_miss": float(baseline_miss), "baseline_periods": int(baseline_periods),
                "n_boot": int(n_boot), "samples_per_period": int(samples_per_period),
                "periods": int(periods), "statistics": list(statistics),
                "noise_model": "frequency domain, circular complex Gaussian per line, "
                               "eq. (1) of fracmon_ros.core.identification.uncertainty "
                               "(flat output spectrum)"}
    return RocTable(rows, settings)
