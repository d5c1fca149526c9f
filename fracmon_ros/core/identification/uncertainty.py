"""Uncertainty of the identified orders, and alert thresholds that follow from it.

**Noise model (frequency domain).**  A measured line is ``Ĝ_i = G_i (1 + σ_m,i ξ₁ + j σ_φ,i ξ₂)``
with independent standard normal ``ξ`` — circular complex Gaussian noise, relative 1-σ
``σ_m,i`` on ``|G|`` and 1-σ ``σ_φ,i`` (rad) on ``∠G`` (for circular noise ``σ_m = σ_φ``), the
quantities :class:`~fracmon_ros.core.measurement.frf.FrequencyResponse` reports as
``magnitude_std`` and
``phase_std``.  :func:`line_noise_std` maps a *time-domain* output SNR onto it.  With white noise
of standard deviation ``σ = rms(x)·10^(−SNR/20)`` on the displacement samples
(:func:`~fracmon_ros.core.measurement.excitation.add_measurement_noise`), a periodic multisine of
``N`` samples
per period, ``P`` periods averaged and output line amplitudes ``A_k = c·u_k`` (so
``rms(x)² = c² Σ u_k²/2``), the DFT line estimate ``X(h) = (2/N) Σ x_n e^{−j2πhn/N}`` carries
complex noise of variance ``4σ²/(N P)``, hence

    σ_m,k = σ_φ,k = sqrt(4σ²/(2NP)) / A_k = 10^(−SNR/20) · sqrt(Σ_j u_j²) / (u_k sqrt(N P)).   (1)

For a flat output spectrum (``u_k = 1``, amplitudes ∝ 1/|G|) this is ``10^(−SNR/20)·sqrt(K/(NP))``:
the ``N/K`` processing gain of a periodic excitation.  The reference measurement
(docs/science.md#frf-estimation: 25 lines, period 154.7 s, 100 Hz, one period) has ``N = 15470``, so
40 dB gives ``σ = 4.0e−4`` per line.  (A stricter convention without the processing gain, "per-line
SNR", is ``samples_per_period = lines``, ``periods = 1``: σ = 10^(−SNR/20)/√2 ≈ 0.7 % at 40 dB.)

**Confidence intervals: parametric bootstrap.**  ``n_boot`` replicates ``Ĝ* = Ĝ (1 + σ_m ξ₁ +
jσ_φ ξ₂)`` are refitted (Efron & Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 6 and
13).  For the share-weighted mean order and the continuous order (one-term α of
:mod:`~fracmon_ros.core.identification.continuous`) three intervals are available at level ``1 −
a``:

* ``method="normal"`` (default): the standard bootstrap interval ``θ̂ ± z_{1−a/2}·se*`` with the
  bootstrap standard error ``se*`` (Efron & Tibshirani §13.2);
* ``method="percentile"``: ``[q_{a/2}, q_{1−a/2}]`` of the replicates (ibid. §13.3);
* ``method="basic"``: the reflected ``[2θ̂ − q_{1−a/2}, 2θ̂ − q_{a/2}]`` (Davison & Hinkley,
  *Bootstrap Methods and their Application*, 1997, §5.2).

Measured on the 7-layer tree at 40 dB (90 % intervals, coverage of the noise-free value): with
``n_boot = 200`` all three cover 0.90–0.95; with the ``n_boot = 40`` a real-time identifier can
afford, tail quantiles are noisy and percentile/basic drop to 0.78–0.91 while the normal interval
stays at 0.84–0.93 — hence the default (``test/core/identification/test_uncertainty.py`` checks
it).  The normal
interval also uses the very standard errors the alert test (below) is built on.  The grid
dominant order is discrete: its interval is always the percentile interval of the bootstrap
distribution, which is reported too.

**Fast refits.**  A replicate is refitted by one SLSQP run of the grid model started from the
point estimate's solution (warm start, no further starts) — the fit's own machinery:
:func:`~fracmon_ros.core.identification.fit.refine` on the
:class:`~fracmon_ros.core.identification.fit.FitProblem` of the replicate (same cost, analytic
gradient, bounds and normalisation as
:func:`~fracmon_ros.core.identification.fit.fit_fractional_model`); small-noise replicates stay
in the point estimate's basin, so this reproduces the full fit at a fraction of the cost
(checked in the tests).  The continuous order is refitted from the point estimate likewise.
All replicates are refitted at once (:meth:`GridRefit.refit_many`,
:func:`continuous_replicates`, :mod:`~fracmon_ros.core.identification.batch_refit`): SLSQP's
own iterations for every replicate with J evaluated for all of them in one array operation,
first on the orders the point estimate has (the replicates that then violate the KKT conditions
of the whole grid are refitted on the whole grid), and the one-term continuous model by batched
Levenberg–Marquardt; replicate ``b`` draws the ``b``-th pair of normal vectors, as a loop of
:func:`add_line_noise` calls would.

**Alert thresholds.**  :func:`shift_test` compares an estimate with the baseline.  For each
continuous statistic (mean order, continuous order) with bootstrap standard errors ``se_b`` of the
baseline and ``se`` of the estimate (the baseline's when the estimate has none), the shift
``Δ = θ̂ − θ̂_b`` is flagged when

    |Δ| > z_a·se + z_b·se_b,   z_a = Φ⁻¹(1 − α/(2m)),  z_b = Φ⁻¹(1 − β/2),                    (2)

``m`` the number of statistics, ``α`` the false-alarm probability per estimate (default 1e−4) and
``β`` the baseline miss probability (default 0.01).  The design is *conditional on the one
baseline a monitor actually has*: with probability ≥ 1 − β the baseline lies within ``z_b·se_b``
of its true value, and then ``|Δ| ≤ |θ̂ − θ| + |θ̂_b − θ|`` exceeds (2) with probability ≤ α/m
per statistic, ≤ α per estimate (Bonferroni), under the Gaussian approximation.  (The
unconditional two-sample test ``|Δ| > z_a·sqrt(se² + se_b²)`` holds α only on average over
baselines: a baseline 2.5–3 σ off — 1 % of them — raised the healthy false-alarm rate to ~1e−2 in
the ROC runs.)  A baseline pooled from several periods (:func:`pool_confidence`) has a smaller
``se_b`` and so a lower threshold.  The dominant order is flagged when it falls outside every
value the baseline's bootstrap produced (with ``n_boot`` replicates that set has probability
≥ 1 − ~1/n_boot; the measured false-alarm rate is what the tests check).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from scipy.special import ndtri

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.identification.batch_refit import grid_cost, refit_continuous, slsqp_many
from fracmon_ros.core.identification.continuous import (
    ContinuousFit,
    ContinuousModel,
    continuous_bounds,
    fit_continuous_orders,
)
from fracmon_ros.core.identification.fit import (
    FitProblem,
    FitResult,
    fit_fractional_model,
    order_grid,
    refine,
)

__all__ = [
    "REFERENCE_SAMPLES_PER_PERIOD",
    "line_noise_std",
    "add_line_noise",
    "GridRefit",
    "GridEstimate",
    "OrderConfidence",
    "order_confidence",
    "ShiftDecision",
    "shift_test",
    "shift_threshold",
    "detector_thresholds",
    "pool_confidence",
]

REFERENCE_SAMPLES_PER_PERIOD = 15470
"""Samples per period of the reference multisine: 154.7 s at 100 Hz (docs/science.md)."""

_ACTIVE = 1e-9  # as identification.ACTIVE_THRESHOLD


# --------------------------------------------------------------------------- noise model
def line_noise_std(snr_db: float, lines: int,
                   samples_per_period: int = REFERENCE_SAMPLES_PER_PERIOD, periods: int = 1,
                   output_weights: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
    """Per-line relative 1-σ of ``|G|`` (= phase 1-σ in rad) for a time-domain SNR, eq. (1).

    Parameters
    ----------
    snr_db
        Output SNR ``rms(x)/σ`` of the displacement samples (dB).
    lines
        Number of excited lines ``K``.
    samples_per_period
        ``N`` (≥ 2·lines).
    periods
        ``P``, periods averaged.
    output_weights
        The relative output line amplitudes ``u_k`` (default flat output).

    Returns
    -------
    ndarray
        ``σ_m,k = σ_φ,k = 10^(−SNR/20) · sqrt(Σ_j u_j²) / (u_k sqrt(N P))``, one per line.

    Raises
    ------
    ConfigurationError
        A non-finite SNR, fewer than one line, fewer than two samples per line or periods
        below 1, or weights that are not one positive number per line.
    """
    snr = float(snr_db)
    if not math.isfinite(snr):
        raise ConfigurationError(
            f"SNR {snr_db} dB must be finite (the likelihood needs a noise level)")
    if int(lines) < 1 or int(samples_per_period) < 2 * int(lines) or int(periods) < 1:
        raise ConfigurationError(f"need lines ≥ 1, samples_per_period ≥ 2·lines and periods ≥ 1 "
                                 f"(got {lines}, {samples_per_period}, {periods})")
    u = np.ones(int(lines)) if output_weights is None else np.asarray(output_weights, float)
    if u.shape != (int(lines),) or np.any(u <= 0) or np.any(~np.isfinite(u)):
        raise ConfigurationError("output_weights must be one positive number per line")
    return (10.0 ** (-snr / 20.0) * math.sqrt(float(np.sum(u**2)))
            / (u * math.sqrt(int(samples_per_period) * int(periods))))


def add_line_noise(g: np.ndarray, magnitude_std: np.ndarray | float,
                   phase_std: np.ndarray | float,
                   rng: np.random.Generator | int | None = None) -> np.ndarray:
    """``G (1 + σ_m ξ₁ + j σ_φ ξ₂)``: the frequency-domain noise model of this module.

    Parameters
    ----------
    g
        The response.
    magnitude_std, phase_std
        ``σ_m`` (relative) and ``σ_φ`` (rad), per line or for all.
    rng
        Generator or seed of the standard normal ``ξ`` (one pair of vectors per call).

    Returns
    -------
    ndarray of complex
    """
    g = np.asarray(g, dtype=complex)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    sm = np.broadcast_to(np.asarray(magnitude_std, float), g.shape)
    sp = np.broadcast_to(np.asarray(phase_std, float), g.shape)
    xi = gen.standard_normal((2,) + g.shape)
    return g * (1.0 + sm * xi[0] + 1j * sp * xi[1])


# --------------------------------------------------------------------------- fast grid refit
@dataclass(frozen=True)
class GridEstimate:
    """The order statistics of one grid fit.

    Attributes
    ----------
    dominant_order, dominant_orders
        The order of the largest share, and those within ``tie_ratio`` of it.
    mean_order
        The share-weighted mean order ``Σ shares_k α_k``.
    J
        Eq. (4.2) of the fit (NaN when not known).
    theta
        The normalised coefficients ``θ̂``.
    """

    dominant_order: float
    dominant_orders: list[float]
    mean_order: float
    J: float
    theta: np.ndarray


class GridRefit:
    """Warm-started refits of the grid model on fixed lines (see the module docstring).

    Cost ``J = Σ |F − G|/|G|`` with ``F = 1/Σ_k θ_k ŝ^{α_k}`` in normalised frequency
    ``ŝ = s/ω₀`` — :func:`fit_fractional_model` with its default numerator (a constant).

    Parameters
    ----------
    w
        The lines, strictly increasing (rad/s).
    orders
        The grid's orders; None: that of ``resolution`` and ``max_order``.
    resolution, max_order
        The default grid.
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.
    max_iter
        Most SLSQP iterations per refit.

    Raises
    ------
    InputDataError
        Frequencies that are not strictly increasing.
    ConfigurationError
        An invalid grid.
    """

    def __init__(self, w: np.ndarray, orders: np.ndarray | None = None,
                 resolution: str | float | Fraction = Fraction(1, 6),
                 max_order: str | float | Fraction = Fraction(13, 6),
                 tie_ratio: float = 0.8, max_iter: int = 500) -> None:
        w = np.asarray(w, dtype=float)
        if w.ndim != 1 or np.any(np.diff(w) <= 0):
            raise InputDataError("GridRefit needs strictly increasing frequencies")
        self.w = w
        self.orders = order_grid(resolution, max_order) if orders is None else np.asarray(
            orders, dtype=float)
        self.omega0 = float(np.exp(np.mean(np.log(w))))
        self._problem = FitProblem(w / self.omega0, np.ones(w.size, dtype=complex), self.orders,
                                   np.array([0.0]))
        self.tie_ratio = float(tie_ratio)
        self.max_iter = int(max_iter)

    def theta_from_fit(self, fit: FitResult) -> np.ndarray:
        """The normalised coefficients ``θ̂`` of a :class:`FitResult` on the same grid.

        Parameters
        ----------
        fit
            A constant-numerator fit on this grid and band.

        Returns
        -------
        ndarray
            ``θ̂_k = a_k ω₀^{α_k} / numerator``.

        Raises
        ------
        InputDataError
            The fit has another grid, band or numerator.
        """
        if fit.numerator_orders.size != 1 or not np.array_equal(fit.orders, self.orders) \
                or not np.isclose(fit.omega0, self.omega0):
            raise InputDataError("the fit has another grid, band or numerator than this refitter")
        return fit.coefficients / fit.numerator * self.omega0 ** self.orders

    def refit(self, g: np.ndarray, theta0: np.ndarray) -> GridEstimate:
        """One SLSQP run from ``theta0`` (bounds θ ≥ 0).

        Parameters
        ----------
        g
            The response on the refitter's lines.
        theta0
            The start ``θ̂``.

        Returns
        -------
        GridEstimate

        Notes
        -----
        The fit runs on ``g/c`` with ``θ' = c·θ``, ``c`` the geometric mean of ``|g|`` (J is
        scale-free), so the coefficients are O(1) whatever the unit of the response.
        """
        g = np.asarray(g, dtype=complex)
        # gain-normalised (J is scale-free): fit g/c with θ' = c·θ, so that the coefficients
        # are O(1) whatever the unit of the response
        c = float(np.exp(np.mean(np.log(np.abs(g)))))
        gn = g / c
        problem = self._problem.with_data(gn)
        theta, _ = refine(problem, np.asarray(theta0, float) * c, self.max_iter)
        return self.statistics(theta / c, problem(theta)[0])

    def refit_many(self, g: np.ndarray, theta0: np.ndarray) -> list[GridEstimate]:
        """:meth:`refit` of every row of ``g`` (B × lines) from ``theta0``, all rows stepped
        together (:func:`~fracmon_ros.core.identification.batch_refit.slsqp_many`).

        First SLSQP on the orders present in ``theta0`` only; a row whose end point meets the
        KKT conditions of the whole grid (no absent order with ``∂J/∂θ_k < −1e−7·max(1, J)``,
        the working-set rule of :func:`~fracmon_ros.core.identification.fit.fit_fractional_model`)
        is done — the same optimality conditions as SLSQP on all orders, at the cost of the few
        present; the other rows are refitted on the whole grid from ``theta0``, as :meth:`refit`
        does.

        Parameters
        ----------
        g
            One response per replicate (B × lines).
        theta0
            The common start ``θ̂``.

        Returns
        -------
        list of GridEstimate
            One per row.
        """
        g = np.asarray(g, dtype=complex)
        c = np.exp(np.mean(np.log(np.abs(g)), axis=1))
        gn = g / c[:, None]
        inv = 1.0 / np.abs(gn)
        stack = self._problem.den_stack
        start = np.clip(np.asarray(theta0, float), 0.0, None)[None, :] * c[:, None]
        theta = np.zeros_like(start)

        def solve(rows: np.ndarray, idx: np.ndarray) -> None:
            columns = stack[:, idx]

            def cost(sub: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                return grid_cost(columns, gn[rows[sub]], inv[rows[sub]], x)

            theta[rows] = 0.0
            theta[np.ix_(rows, idx)], _ = slsqp_many(cost, start[np.ix_(rows, idx)],
                                                    self.max_iter)

        every, support = np.arange(start.shape[1]), np.flatnonzero(start[0] > 0)
        solve(np.arange(g.shape[0]), support)
        if support.size < every.size:
            j, grad = grid_cost(stack, gn, inv, theta)
            again = np.flatnonzero(np.any(
                (theta <= 0) & (grad < -1e-7 * np.maximum(1.0, j)[:, None]), axis=1))
            if again.size:
                solve(again, every)
        j, _ = grid_cost(stack, gn, inv, theta)
        return [self.statistics(theta[b] / c[b], float(j[b])) for b in range(g.shape[0])]

    def statistics(self, theta: np.ndarray, j: float = float("nan")) -> GridEstimate:
        """Dominant order(s) and share-weighted mean order of normalised coefficients θ̂.

        Parameters
        ----------
        theta
            ``θ̂``; terms below 1e-9 of the largest count as absent.
        j
            Its J, carried along.

        Returns
        -------
        GridEstimate
        """
        d_hat = theta.copy()
        d_hat[d_hat < _ACTIVE * d_hat.max()] = 0.0
        den = d_hat * self.omega0 ** (-self.orders)
        shares = den / den.sum()
        top = float(shares.max())
        idx = [i for i in np.argsort(-shares, kind="stable") if shares[i] >= self.tie_ratio * top]
        return GridEstimate(float(self.orders[idx[0]]), [float(self.orders[i]) for i in idx],
                            float(shares @ self.orders), j, theta)


# --------------------------------------------------------------------------- bootstrap CIs
@dataclass
class OrderConfidence:
    """Point estimates, bootstrap standard errors and confidence intervals of the orders.

    ``dominant_distribution`` maps each dominant order seen in the bootstrap to its frequency.
    Continuous-order fields are NaN when ``continuous=False``.

    Attributes
    ----------
    level
        Level of the intervals.
    method
        ``"normal"``, ``"percentile"``, ``"basic"`` or (:func:`pool_confidence`) ``"pooled"``.
    n_boot
        Replicates.
    dominant_order, dominant_ci, dominant_distribution
        Point estimate, percentile interval and bootstrap distribution of the grid's dominant
        order.
    mean_order, mean_ci, mean_std
        Point estimate, interval and bootstrap standard error of the share-weighted mean order.
    continuous_order, continuous_ci, continuous_std
        The same of the one-term continuous order ``α₁``.
    samples
        The replicates' statistics (``dominant``, ``mean``, ``continuous``).
    """

    level: float
    method: str
    n_boot: int
    dominant_order: float
    dominant_ci: tuple[float, float]
    dominant_distribution: dict[float, float]
    mean_order: float
    mean_ci: tuple[float, float]
    mean_std: float
    continuous_order: float = float("nan")
    continuous_ci: tuple[float, float] = (float("nan"), float("nan"))
    continuous_std: float = float("nan")
    samples: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary (without the samples).

        Returns
        -------
        dict
            Every field but ``samples``; the distribution keyed by the orders as text.
        """
        return {"level": self.level, "method": self.method, "n_boot": self.n_boot,
                "dominant_order": self.dominant_order, "dominant_ci": list(self.dominant_ci),
                "dominant_distribution": {f"{k:.6g}": v
                                          for k, v in self.dominant_distribution.items()},
                "mean_order": self.mean_order, "mean_ci": list(self.mean_ci),
                "mean_std": self.mean_std, "continuous_order": self.continuous_order,
                "continuous_ci": list(self.continuous_ci),
                "continuous_std": self.continuous_std}

    @classmethod
    def from_dict(cls, data: Mapping) -> OrderConfidence:
        """Inverse of :meth:`as_dict` (without the bootstrap samples).

        Parameters
        ----------
        data
            What :meth:`as_dict` returned (the continuous fields and the distribution may be
            missing).

        Returns
        -------
        OrderConfidence

        Raises
        ------
        InputDataError
            A missing field or a bad value.
        """
        try:
            return cls(
                level=float(data["level"]), method=str(data["method"]),
                n_boot=int(data["n_boot"]), dominant_order=float(data["dominant_order"]),
                dominant_ci=_pair(data["dominant_ci"]),
                dominant_distribution={float(k): float(v) for k, v in
                                       dict(data.get("dominant_distribution", {})).items()},
                mean_order=float(data["mean_order"]), mean_ci=_pair(data["mean_ci"]),
                mean_std=float(data["mean_std"]),
                continuous_order=float(data.get("continuous_order", math.nan)),
                continuous_ci=_pair(data.get("continuous_ci", (math.nan, math.nan))),
                continuous_std=float(data.get("continuous_std", math.nan)))
        except KeyError as exc:
            raise InputDataError(f"order confidence: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise InputDataError(f"order confidence: bad field value ({exc})") from None


def _upper_quantile(tail: float) -> float:
    """``Φ⁻¹(1 − tail)``, the standard normal quantile with upper-tail probability ``tail``.

    Computed as ``−ndtri(tail)`` (ndtri = Φ⁻¹), which is what ``scipy.stats.norm.isf`` does and
    exact for small tails; scipy.special, not scipy.stats, because importing scipy.stats costs
    every process that imports this module ~0.6 s CPU.
    """
    return -float(ndtri(tail))


def _pair(values) -> tuple[float, float]:
    lo, hi = (float(v) if v is not None else math.nan for v in values)
    return lo, hi


def _interval(point: float, samples: np.ndarray, level: float, method: str) -> tuple[float, float]:
    a = (1.0 - level) / 2.0
    if method == "normal":
        half = _upper_quantile(a) * float(np.std(samples, ddof=1))
        return float(point - half), float(point + half)
    lo, hi = np.quantile(samples, [a, 1.0 - a])
    if method == "percentile":
        return float(lo), float(hi)
    return float(2 * point - hi), float(2 * point - lo)


def order_confidence(w: np.ndarray, g: np.ndarray, magnitude_std: np.ndarray | float,
                     phase_std: np.ndarray | float, n_boot: int = 200,
                     rng: np.random.Generator | int | None = None, level: float = 0.9,
                     method: str = "normal", fit: FitResult | None = None,
                     warm_start: FitResult | None = None,
                     continuous: bool = True, continuous_fit: ContinuousFit | None = None,
                     continuous_start: ContinuousFit | None = None,
                     continuous_weights: str = "uniform",
                     resolution: str | float | Fraction = Fraction(1, 6),
                     max_order: str | float | Fraction = Fraction(13, 6),
                     tie_ratio: float = 0.8) -> OrderConfidence:
    """Parametric-bootstrap confidence intervals of the dominant, mean and continuous orders.

    ``fit`` (the grid fit of ``g``, e.g. the identifier's own) and ``continuous_fit`` (a
    one-term fit of ``g`` with the weighting ``continuous_weights`` asks for) are reused as point
    estimates and warm starts; otherwise they are computed here — by the full
    multi-start fits, or, given ``warm_start`` / ``continuous_start`` (fits of a nearby condition
    on the same lines, e.g. the baseline), by one warm-started refit each (the fast path).

    ``continuous_weights="uniform"`` (default) fits the continuous order with equal weights on
    every line, ``"measured"`` with the given per-line noise.  The one-term model does not fit the
    network exactly, and under such misspecification the weighted estimate depends on the weights:
    measured noise levels scatter by 20–30 % per line from one period to the next (one period,
    four noise bins), which moved the time-domain pipeline's continuous order by ±2e−3 between
    healthy periods — 40× its bootstrap spread — against ±1e−4 with uniform weights.  Fixed
    weights make the statistic comparable across estimates; the replicates still carry the
    measured noise.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    magnitude_std, phase_std
        Per-line noise ``σ_m`` (relative) and ``σ_φ`` (rad), finite and ≥ 0.
    n_boot
        Replicates (≥ 10).
    rng
        Generator or seed; replicate ``b`` takes the ``b``-th pair of draws.
    level
        Level of the intervals, in (0, 1).
    method
        ``"normal"``, ``"basic"`` or ``"percentile"`` (module docstring).
    fit, warm_start
        The grid fit of ``g``, or a fit of a nearby condition on the same lines (see above).
    continuous
        Also the continuous order.
    continuous_fit, continuous_start
        The one-term fit of ``g``, or of a nearby condition (see above).
    continuous_weights
        ``"uniform"`` or ``"measured"``.
    resolution, max_order, tie_ratio
        The grid fit's, when it is made here.

    Returns
    -------
    OrderConfidence

    Raises
    ------
    InputDataError
        Frequencies and response of different shapes, invalid noise levels, or a ``fit`` on
        another grid, band or numerator.
    ConfigurationError
        A level, method, ``n_boot`` or ``continuous_weights`` out of range, or a
        ``continuous_fit`` without a one-term model.

    Notes
    -----
    Replicates ``Ĝ* = Ĝ (1 + σ_m ξ₁ + jσ_φ ξ₂)`` refitted from the point estimate
    (:meth:`GridRefit.refit_many`, :func:`continuous_replicates`); intervals as in the module
    docstring (Efron & Tibshirani 1993, §13.2–13.3; Davison & Hinkley 1997, §5.2); the dominant
    order's is always the percentile interval.
    """
    w = np.asarray(w, dtype=float)
    g = np.asarray(g, dtype=complex)
    if w.ndim != 1 or w.shape != g.shape:
        raise InputDataError("frequencies and response must be 1-D and the same length")
    if not 0 < level < 1:
        raise ConfigurationError(f"level {level} must be in (0, 1)")
    if method not in ("normal", "basic", "percentile"):
        raise ConfigurationError(f"method {method!r} is not 'normal', 'basic' or 'percentile'")
    if int(n_boot) < 10:
        raise ConfigurationError(f"n_boot {n_boot} must be ≥ 10")
    sm = np.broadcast_to(np.asarray(magnitude_std, float), g.shape)
    sp = np.broadcast_to(np.asarray(phase_std, float), g.shape)
    if np.any(~np.isfinite(sm)) or np.any(sm < 0) or np.any(~np.isfinite(sp)) or np.any(sp < 0):
        raise InputDataError("magnitude_std and phase_std must be finite and ≥ 0")
    order = np.argsort(w)
    w, g, sm, sp = w[order], g[order], sm[order], sp[order]
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    if continuous_weights not in ("uniform", "measured"):
        raise ConfigurationError(f"continuous_weights {continuous_weights!r} is not 'uniform' or "
                                 "'measured'")
    if continuous_weights == "uniform":
        weights: tuple = (None, None)
    else:
        weights = (np.where(sm > 0, sm, 1.0), np.where(sp > 0, sp, 1.0))
    if fit is not None:
        refit = GridRefit(w, orders=fit.orders, tie_ratio=tie_ratio)
        theta0 = refit.theta_from_fit(fit)
        point = refit.statistics(theta0, fit.J)
    elif warm_start is not None:
        refit = GridRefit(w, orders=warm_start.orders, tie_ratio=tie_ratio)
        point = refit.refit(g, refit.theta_from_fit(warm_start))
        theta0 = point.theta
    else:
        fit = fit_fractional_model(w, g, resolution=resolution, max_order=max_order,
                                   tie_ratio=tie_ratio)
        refit = GridRefit(w, orders=fit.orders, tie_ratio=tie_ratio)
        theta0 = refit.theta_from_fit(fit)
        point = refit.statistics(theta0, fit.J)
    if continuous and continuous_fit is None:
        if continuous_start is not None:
            continuous_fit = fit_continuous_orders(w, g, *weights, terms=(1,),
                                                   initial=[continuous_start.model(1)])
        else:
            continuous_fit = fit_continuous_orders(w, g, *weights, grid_fit=fit, terms=(1,))
    one_term = continuous_fit.model(1) if continuous and continuous_fit is not None else None

    # replicate b takes the b-th pair of draws, as one add_line_noise call per replicate would
    xi = gen.standard_normal((int(n_boot), 2, g.size))
    replicates = g * (1.0 + sm * xi[:, 0] + 1j * sp * xi[:, 1])
    estimates = refit.refit_many(replicates, theta0)
    dom = np.array([est.dominant_order for est in estimates])
    mean = np.array([est.mean_order for est in estimates])
    cont = np.full(n_boot, np.nan)
    if one_term is not None:
        cont = continuous_replicates(w, replicates, weights, one_term)
    a = (1.0 - level) / 2.0
    d_lo, d_hi = np.quantile(dom, [a, 1.0 - a], method="inverted_cdf")
    values, counts = np.unique(dom, return_counts=True)
    out = OrderConfidence(
        level=float(level), method=method, n_boot=int(n_boot),
        dominant_order=point.dominant_order, dominant_ci=(float(d_lo), float(d_hi)),
        dominant_distribution={float(v): float(c / n_boot) for v, c in
                               zip(values, counts, strict=True)},
        mean_order=point.mean_order,
        mean_ci=_interval(point.mean_order, mean, level, method),
        mean_std=float(np.std(mean, ddof=1)),
        samples={"dominant": dom, "mean": mean})
    if one_term is not None:
        alpha = float(one_term.orders[1])
        out.continuous_order = alpha
        out.continuous_ci = _interval(alpha, cont, level, method)
        out.continuous_std = float(np.std(cont, ddof=1))
        out.samples["continuous"] = cont
    return out


def continuous_replicates(w: np.ndarray, g: np.ndarray, weights: tuple, start: ContinuousModel
                          ) -> np.ndarray:
    """The one-term order ``α₁`` refitted to every row of ``g`` (B × lines) from ``start``:
    :func:`~fracmon_ros.core.identification.continuous.fit_continuous_orders` with
    ``initial=[start]``, all rows at once
    (:func:`~fracmon_ros.core.identification.batch_refit.refit_continuous`); a row that solver
    does not finish is refitted by that function."""
    w_hat = w / float(np.exp(np.mean(np.log(w))))
    inv = [np.ones(w.size) if s is None else 1.0 / np.asarray(s, float) for s in weights]
    lower, upper = continuous_bounds(1)
    theta0 = np.clip(start.params, lower + 1e-9, upper - 1e-9)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_g = np.log(g)
    batch = refit_continuous(np.log(1j * w_hat), log_g, inv[0], inv[1],
                             np.broadcast_to(theta0, (g.shape[0], theta0.size)), lower, upper)
    out = batch.theta[:, 3].copy()
    for b in np.flatnonzero(~batch.converged):
        out[b] = fit_continuous_orders(w, g[b], *weights, terms=(1,),
                                       initial=[start]).single_order
    return out


# --------------------------------------------------------------------------- alert thresholds
@dataclass(frozen=True)
class ShiftDecision:
    """Outcome of :func:`shift_test`: per-statistic shifts, thresholds and the verdict.

    Attributes
    ----------
    shifted
        Any statistic shifted.
    statistics
        Per statistic: ``delta``, ``threshold``, ``z``, ``shifted`` (and ``ratio`` of
        ``|delta|`` to the threshold for the continuous ones).
    false_alarm
        The design false-alarm probability per estimate ``α``.
    z_threshold
        ``z_a`` of eq. (2).
    """

    shifted: bool
    statistics: dict[str, dict[str, float | bool]]
    false_alarm: float
    z_threshold: float

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            Every field by name.
        """
        return {"shifted": self.shifted, "false_alarm": self.false_alarm,
                "z_threshold": self.z_threshold, "statistics": self.statistics}


def shift_threshold(false_alarm: float = 1e-4, statistics: int = 2) -> float:
    """``z_a = Φ⁻¹(1 − α/(2m))`` of eq. (2): two-sided, Bonferroni over ``m`` statistics.

    Parameters
    ----------
    false_alarm
        ``α``, in (0, 1).
    statistics
        ``m`` (at least 1 is used).

    Returns
    -------
    float

    Raises
    ------
    ConfigurationError
        ``α`` outside (0, 1).
    """
    if not 0 < false_alarm < 1:
        raise ConfigurationError(f"false_alarm {false_alarm} must be in (0, 1)")
    return _upper_quantile(false_alarm / (2 * max(1, int(statistics))))


def _baseline_z(baseline_miss: float) -> float:
    if not 0 < baseline_miss < 1:
        raise ConfigurationError(f"baseline_miss {baseline_miss} must be in (0, 1)")
    return _upper_quantile(baseline_miss / 2)


_CONTINUOUS_STATS = {"mean": ("mean_order", "mean_std"),
                     "continuous": ("continuous_order", "continuous_std")}


def shift_test(baseline: OrderConfidence, estimate: OrderConfidence | Mapping[str, float],
               false_alarm: float = 1e-4, baseline_miss: float = 0.01,
               statistics: Sequence[str] = ("dominant", "mean", "continuous")) -> ShiftDecision:
    """Has the order shifted from ``baseline``?  Eq. (2) of the module docstring.

    ``estimate`` is an :class:`OrderConfidence` or a mapping with ``dominant_order``,
    ``mean_order`` and ``continuous_order`` and optionally their standard errors ``mean_std``,
    ``continuous_std``; missing standard errors are taken as the baseline's — right only for an
    estimate as noisy as the baseline (not for a baseline pooled over several periods: there the
    single-period standard error is the baseline's times sqrt(periods)).

    Parameters
    ----------
    baseline
        The baseline's confidence.
    estimate
        The estimate's.
    false_alarm
        ``α``, the design false-alarm probability per estimate.
    baseline_miss
        ``β``, the probability that the baseline is further off than ``z_b·se_b``.
    statistics
        Tested among ``"dominant"``, ``"mean"``, ``"continuous"`` (a continuous one only when
        the baseline has its standard error).

    Returns
    -------
    ShiftDecision

    Raises
    ------
    ConfigurationError
        An unknown statistic, or ``α``, ``β`` outside (0, 1).

    Notes
    -----
    Continuous statistics: ``|Δ| > z_a·se + z_b·se_b`` (eq. 2); the dominant order: shifted
    when it lies outside every value of the baseline's bootstrap (and, for an estimate with a
    distribution, the baseline's lies outside every value of the estimate's).
    """
    unknown = set(statistics) - {"dominant", *_CONTINUOUS_STATS}
    if unknown:
        raise ConfigurationError(
            f"unknown statistics {sorted(unknown)}; use dominant, mean, continuous")

    def get(name: str) -> float:
        if isinstance(estimate, OrderConfidence):
            return float(getattr(estimate, name))
        return float(estimate.get(name, float("nan")))

    cont = [s for s in statistics if s in _CONTINUOUS_STATS
            and math.isfinite(getattr(baseline, _CONTINUOUS_STATS[s][1]))]
    z_star = shift_threshold(false_alarm, len(cont))
    z_base = _baseline_z(baseline_miss)
    out: dict[str, dict[str, float | bool]] = {}
    for name in cont:
        point, std = _CONTINUOUS_STATS[name]
        se_b = float(getattr(baseline, std))
        se_e = get(std)
        if not math.isfinite(se_e):
            se_e = se_b
        delta = get(point) - float(getattr(baseline, point))
        threshold = z_star * se_e + z_base * se_b
        se = math.hypot(se_b, se_e)
        z = abs(delta) / se if se > 0 else (math.inf if delta else 0.0)
        out[name] = {"delta": delta, "threshold": threshold, "z": z,
                     "ratio": abs(delta) / threshold if threshold > 0 else math.inf,
                     "shifted": bool(math.isfinite(delta) and abs(delta) > threshold)}
    if "dominant" in statistics:
        support = set(baseline.dominant_distribution) or {baseline.dominant_order}
        new = get("dominant_order")
        outside = all(abs(new - v) > 1e-9 for v in support)
        if isinstance(estimate, OrderConfidence) and estimate.dominant_distribution:
            outside = outside and all(abs(baseline.dominant_order - v) > 1e-9
                                      for v in estimate.dominant_distribution)
        out["dominant"] = {"delta": new - baseline.dominant_order,
                           "threshold": _dominant_threshold(baseline), "z": float("nan"),
                           "shifted": bool(outside)}
    return ShiftDecision(any(bool(v["shifted"]) for v in out.values()), out,
                         float(false_alarm), z_star)


def _dominant_threshold(baseline: OrderConfidence, step: float = 1 / 6) -> float:
    support = set(baseline.dominant_distribution) or {baseline.dominant_order}
    return max(abs(v - baseline.dominant_order) for v in support) + 0.5 * step


def detector_thresholds(baseline: OrderConfidence, false_alarm: float = 1e-4,
                        baseline_miss: float = 0.01, step: float = 1 / 6) -> dict[str, float]:
    """Thresholds for :class:`~fracmon_ros.core.diagnosis.detection.DamageDetector` from the
    baseline CI.

    ``mean_threshold = (z_a + z_b)·se_mean`` — eq. (2) for an estimate as noisy as the baseline
    (z_a for two statistics, as in :func:`shift_test`), likewise ``continuous_threshold``;
    ``dominant_threshold`` = the largest dominant-order excursion the baseline bootstrap showed
    plus half a grid ``step`` (any move to a value never seen in the bootstrap is flagged).

    Parameters
    ----------
    baseline
        The baseline's confidence.
    false_alarm, baseline_miss
        ``α`` and ``β`` of eq. (2).
    step
        The grid step of the dominant order.

    Returns
    -------
    dict
        ``dominant_threshold``, ``mean_threshold`` and ``continuous_threshold``.

    Raises
    ------
    ConfigurationError
        ``α`` or ``β`` outside (0, 1).
    """
    z = shift_threshold(false_alarm, 2) + _baseline_z(baseline_miss)
    return {"dominant_threshold": _dominant_threshold(baseline, step),
            "mean_threshold": z * baseline.mean_std,
            "continuous_threshold": z * baseline.continuous_std}


def pool_confidence(confidences: Sequence[OrderConfidence],
                    effective: float | None = None) -> OrderConfidence:
    """A baseline pooled from several independent healthy estimates (e.g. consecutive periods).

    Points are averaged, standard errors become ``sqrt(Σ se_i²)/M`` (the standard error of the
    mean of ``M`` independent estimates), intervals are normal intervals at the first one's
    level, and the dominant-order distributions are averaged (the dominant interval spans their
    support); ``dominant_order`` is the most frequent point estimate.

    ``effective`` (``1 ≤ M_eff ≤ M``): estimates that share data are not independent — sliding
    windows that overlap average the same noise — and their mean is only as good as the mean
    of ``M_eff`` independent ones; the standard errors are then scaled by ``sqrt(M/M_eff)``
    (e.g. three one-period windows a quarter period apart span 1.5 periods: ``M_eff = 1.5``).

    Parameters
    ----------
    confidences
        The estimates' confidences.
    effective
        ``M_eff``, clipped to [1, M]; None: ``M``.

    Returns
    -------
    OrderConfidence
        Method ``"pooled"``, ``n_boot`` the sum of the estimates'.

    Raises
    ------
    InputDataError
        Nothing to pool.
    """
    items = list(confidences)
    if not items:
        raise InputDataError("nothing to pool")
    m = len(items)
    m_eff = float(m if effective is None else min(max(float(effective), 1.0), m))
    inflate = math.sqrt(m / m_eff)
    level = items[0].level
    z = _upper_quantile((1 - level) / 2)

    def pooled(point: str, std: str) -> tuple[float, float, tuple[float, float]]:
        p = float(np.mean([getattr(c, point) for c in items]))
        se = float(math.sqrt(sum(getattr(c, std) ** 2 for c in items)) / m) * inflate
        return p, se, (p - z * se, p + z * se)

    mean, mean_std, mean_ci = pooled("mean_order", "mean_std")
    cont, cont_std, cont_ci = pooled("continuous_order", "continuous_std")
    dist: dict[float, float] = {}
    for c in items:
        for k, v in c.dominant_distribution.items():
            dist[k] = dist.get(k, 0.0) + v / m
    points = [c.dominant_order for c in items]
    dominant = max(set(points), key=points.count)
    support = sorted(dist)
    return OrderConfidence(level=level, method="pooled", n_boot=sum(c.n_boot for c in items),
                           dominant_order=dominant,
                           dominant_ci=(min(support), max(support)) if support else (
                               dominant, dominant),
                           dominant_distribution=dist, mean_order=mean, mean_ci=mean_ci,
                           mean_std=mean_std, continuous_order=cont, continuous_ci=cont_ci,
                           continuous_std=cont_std)
