"""Continuous (non-commensurate) orders: refine the grid fit's dominant order(s) as free parameters.

The grid fit (:func:`~fracmon_ros.core.identification.fit.fit_fractional_model`) places orders on a
fixed grid (1/6 by default), so an order between grid points shows up as two neighbouring terms
sharing the weight.  Here the orders themselves are parameters.  With ``ŝ = s/ω₀`` (ω₀ the band's
geometric centre, as in the grid fit) the ``n``-term model is

    F(s) = N / ( Σ_{k=1..n} c_k ŝ^{α_k} + c₀ ),   c_k ≥ 0,  0 ≤ α_k ≤ max_order,               (1)

one term ``N/(c₁ŝ^{α₁} + c₀)`` or two ``N/(c₂ŝ^{α₂} + c₁ŝ^{α₁} + c₀)`` (a non-commensurate
fractional model: Podlubny, *Fractional Differential Equations*, 1999, §3; Valério & Sá da Costa,
*An Introduction to Fractional Control*, 2013, ch. 4).  Parameters ``θ = (ln N, ln c₀, ln c_k,
α_k)`` are fitted by weighted nonlinear least squares on the complex logarithm — the Gaussian
log-likelihood of the per-line noise (relative magnitude 1-σ ``σ_m,i``, phase 1-σ ``σ_φ,i``):

    χ²(θ) = Σ_i (Re ln(F_i/Ĝ_i) / σ_m,i)² + (∠(F_i/Ĝ_i) / σ_φ,i)²,                            (2)

by ``scipy.optimize.least_squares`` (trust-region reflective) with the analytic Jacobian
``∂ln F/∂ln N = 1``, ``∂ln F/∂ln c_k = −c_k ŝ^{α_k}/D``, ``∂ln F/∂α_k = −c_k ŝ^{α_k} ln ŝ / D``,
started from the grid fit's dominant orders.

**Number of terms.**  Chosen by an information criterion on the weighted residuals (``n_r = 2K``
real residuals, ``p = 2n + 2`` parameters): with the noise scale taken as known (``scale="known"``)
``AIC = χ² + 2p``, ``BIC = χ² + p ln n_r``; with it estimated (``scale="estimated"``, the default,
robust to model error dominating the noise) ``AIC = n_r ln(χ²/n_r) + 2p`` and
``BIC = n_r ln(χ²/n_r) + p ln n_r`` (Burnham & Anderson 2002, §2.2; Schwarz 1978).

Reported: every model's orders, coefficients and shares in rad/s units (``c_k ω₀^(−α_k)``,
normalised to sum 1 — the grid fit's convention), the selected model and its dominant order (the
largest share), and ``single_order``, the one-term ``α₁``: one number that moves continuously with
damage and is the natural statistic to track (used by
:mod:`~fracmon_ros.core.identification.uncertainty`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from fracmon_ros.core.errors import ConfigurationError, InputDataError, NumericalError

__all__ = ["ContinuousModel", "ContinuousFit", "fit_continuous_orders", "fit_continuous_model",
           "continuous_bounds"]

_LOG_BOUND = 60.0


@dataclass(frozen=True)
class ContinuousModel:
    """One fitted model (1) of the module docstring.

    Attributes
    ----------
    terms
        Number of fractional terms ``n``.
    orders
        ``α_k`` ascending, the constant term (order 0) first.
    coefficients
        ``c_k`` in rad/s units (``ĉ_k ω₀^(−α_k)``), scaled so the highest order's is 1.
    numerator
        ``N`` in the same scaling.
    chi2
        ``χ²`` of eq. (2) at the solution.
    aic, bic
        The information criteria (module docstring).
    params
        Raw parameters ``(ln N̂, ln ĉ₀, ln ĉ_k…, α_k…)`` in normalised frequency (warm starts).
    omega0
        The band's geometric centre ``ω₀`` (rad/s).
    """

    terms: int
    orders: np.ndarray
    coefficients: np.ndarray
    numerator: float
    chi2: float
    aic: float
    bic: float
    params: np.ndarray
    """Raw parameters ``(ln N̂, ln ĉ₀, ln ĉ_k…, α_k…)`` in normalised frequency (warm starts)."""
    omega0: float

    @property
    def shares(self) -> np.ndarray:
        """``c_k / Σ c`` (rad/s units, the grid fit's convention)."""
        return self.coefficients / self.coefficients.sum()

    @property
    def dominant_order(self) -> float:
        """The order of the largest share."""
        return float(self.orders[int(np.argmax(self.shares))])

    def evaluate(self, w: np.ndarray) -> np.ndarray:
        """The model's response ``F(jω) = N / Σ c_k (jω)^{α_k}``.

        Parameters
        ----------
        w
            Frequencies (rad/s).

        Returns
        -------
        ndarray of complex
        """
        s = 1j * np.asarray(w, dtype=float)
        return self.numerator / (np.power.outer(s, self.orders) @ self.coefficients)

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            Terms, orders, coefficients, shares, numerator, ``χ²``, AIC, BIC and the dominant
            order.
        """
        return {"terms": self.terms, "orders": self.orders.tolist(),
                "coefficients": self.coefficients.tolist(), "shares": self.shares.tolist(),
                "numerator": self.numerator, "chi2": self.chi2, "aic": self.aic, "bic": self.bic,
                "dominant_order": self.dominant_order}


@dataclass(frozen=True)
class ContinuousFit:
    """All fitted models and the one selected by ``criterion``.

    Attributes
    ----------
    models
        The fitted models, by number of terms.
    selected
        The one of least ``criterion``.
    criterion
        ``"aic"`` or ``"bic"``.
    scale
        ``"known"`` or ``"estimated"`` noise scale of the criteria.
    extra
        Further diagnostics (empty by default).
    """

    models: tuple[ContinuousModel, ...]
    selected: ContinuousModel
    criterion: str
    scale: str
    extra: dict = field(default_factory=dict)

    @property
    def dominant_order(self) -> float:
        """Dominant order (largest share) of the selected model."""
        return self.selected.dominant_order

    @property
    def terms(self) -> int:
        """Number of terms of the selected model."""
        return self.selected.terms

    @property
    def single_order(self) -> float:
        """α₁ of the one-term model (NaN if it was not fitted)."""
        for m in self.models:
            if m.terms == 1:
                return float(m.orders[1])
        return float("nan")

    def model(self, terms: int) -> ContinuousModel:
        """The fitted model with ``terms`` terms.

        Parameters
        ----------
        terms
            Number of fractional terms.

        Returns
        -------
        ContinuousModel

        Raises
        ------
        ConfigurationError
            No such model was fitted.
        """
        for m in self.models:
            if m.terms == terms:
                return m
        raise ConfigurationError(f"no {terms}-term model was fitted")

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            The selected terms, dominant and single orders, criterion, scale and every model's
            summary.
        """
        return {"selected_terms": self.terms, "dominant_order": self.dominant_order,
                "single_order": self.single_order, "criterion": self.criterion,
                "scale": self.scale, "models": [m.as_dict() for m in self.models]}


class _Residuals:
    """Weighted log residuals (2) of model (1) and their Jacobian, normalised frequency."""

    def __init__(self, w_hat: np.ndarray, g: np.ndarray, inv_m: np.ndarray, inv_p: np.ndarray,
                 terms: int) -> None:
        self.s = 1j * w_hat
        self.log_s = np.log(self.s)
        self.log_g = np.log(g)
        self.inv_m, self.inv_p = inv_m, inv_p
        self.n = terms

    def _parts(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.n
        c = np.exp(theta[1:n + 2])                       # c0, c1 … cn
        alpha = theta[n + 2:]
        powers = np.exp(np.outer(self.log_s, alpha))     # ŝ^α_k, (nf, n)
        terms = np.column_stack([np.full(self.s.shape, c[0]), powers * c[1:]])
        return terms, terms.sum(axis=1), powers

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        _, den, _ = self._parts(theta)
        d = theta[0] - np.log(den) - self.log_g
        return np.concatenate([d.real * self.inv_m, np.angle(np.exp(1j * d.imag)) * self.inv_p])

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        terms, den, _ = self._parts(theta)
        cols = [np.ones_like(den)]
        cols += [-terms[:, k] / den for k in range(self.n + 1)]
        cols += [-terms[:, k + 1] * self.log_s / den for k in range(self.n)]
        jac = np.column_stack(cols)
        return np.vstack([jac.real * self.inv_m[:, None], jac.imag * self.inv_p[:, None]])


def _weights(g: np.ndarray, std: np.ndarray | float | None, name: str) -> np.ndarray:
    if std is None:
        return np.ones(g.shape)
    arr = np.broadcast_to(np.asarray(std, dtype=float), g.shape)
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0):
        raise InputDataError(f"{name} must be finite and positive at every line")
    return 1.0 / arr


def _criteria(chi2: float, n_res: int, p: int, scale: str) -> tuple[float, float]:
    if scale == "known":
        return chi2 + 2 * p, chi2 + p * np.log(n_res)
    base = n_res * np.log(max(chi2, 1e-300) / n_res)
    return base + 2 * p, base + p * np.log(n_res)


def continuous_bounds(terms: int, max_order: float = 2.5) -> tuple[np.ndarray, np.ndarray]:
    """The box of ``θ = (ln N̂, ln ĉ₀, ln ĉ_k…, α_k…)``: logs within ±60, ``0 ≤ α ≤ max_order``.

    Parameters
    ----------
    terms
        Number of fractional terms ``n``.
    max_order
        Highest order.

    Returns
    -------
    tuple of ndarray
        Lower and upper bounds, ``2n + 2`` each.
    """
    lo = np.concatenate([[-_LOG_BOUND] * (terms + 2), [0.0] * terms])
    hi = np.concatenate([[_LOG_BOUND] * (terms + 2), [max_order] * terms])
    return lo, hi


def _solve(res: _Residuals, theta0: np.ndarray, max_order: float,
           max_nfev: int | None) -> tuple[np.ndarray, float]:
    lo, hi = continuous_bounds(res.n, max_order)
    x0 = np.clip(theta0, lo + 1e-9, hi - 1e-9)
    try:
        out = least_squares(res, x0, jac=res.jacobian, bounds=(lo, hi), method="trf",
                            x_scale="jac", max_nfev=max_nfev)
    except ValueError as exc:  # scipy's for a non-finite start; anything else is a bug here
        if np.all(np.isfinite(x0)) and np.all(np.isfinite(res(x0))):
            raise
        raise NumericalError(f"continuous fit: the start model is not finite ({exc})") from exc
    return out.x, float(2.0 * out.cost)


def _start(res: _Residuals, alphas: Sequence[float], gain: float) -> np.ndarray:
    """Start: orders ``alphas``, equal unit coefficients, small constant, gain matched at ω̂=1."""
    n = len(alphas)
    theta = np.concatenate([[0.0, np.log(0.05)], np.zeros(n), np.asarray(alphas, float)])
    # match |F| at the band centre: |N / (Σ c_k + c0)| ≈ gain
    theta[0] = np.log(gain * (n + 0.05))
    return theta


def _model(theta: np.ndarray, chi2: float, terms: int, omega0: float, n_res: int,
           scale: str) -> ContinuousModel:
    c_hat = np.exp(theta[1:terms + 2])
    alpha = np.concatenate([[0.0], theta[terms + 2:]])
    order = np.argsort(alpha, kind="stable")
    alpha, c_hat = alpha[order], c_hat[order]
    coef = c_hat * omega0 ** (-alpha)                  # rad/s units
    scale_by = coef[-1]                                # highest order's coefficient = 1
    aic, bic = _criteria(chi2, n_res, 2 * terms + 2, scale)
    return ContinuousModel(terms, alpha, coef / scale_by, float(np.exp(theta[0]) / scale_by),
                           chi2, float(aic), float(bic), theta.copy(), omega0)


def fit_continuous_model(w: np.ndarray, g: np.ndarray, terms: int,
                         magnitude_std: np.ndarray | float | None = None,
                         phase_std: np.ndarray | float | None = None,
                         starts: Sequence[Sequence[float]] | None = None,
                         initial: ContinuousModel | None = None, max_order: float = 2.5,
                         scale: str = "estimated", max_nfev: int | None = None) -> ContinuousModel:
    """Fit the ``terms``-term model (1) by eq. (2).

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response (at least ``2·terms + 3`` lines).
    terms
        Number of fractional terms (≥ 1).
    magnitude_std, phase_std
        Per-line relative magnitude 1-σ ``σ_m,i`` and phase 1-σ ``σ_φ,i`` (rad), finite and
        positive (a scalar for all lines); None: all lines weigh equally.
    starts
        Start orders, each a sequence of ``terms`` orders; the best solution wins.  None:
        ``0.25, 0.5, 0.75, 1`` (one term) or the increasing pairs of ``0.25, 0.5, 1, 1.75``.
    initial
        A model of the same terms and band centre: a single warm start instead.
    max_order
        Highest order.
    scale
        ``"known"`` or ``"estimated"`` noise scale of the criteria.
    max_nfev
        Most residual evaluations per solve (None: scipy's default).

    Returns
    -------
    ContinuousModel

    Raises
    ------
    InputDataError
        Frequencies and response that do not match or are too few, or noise levels that are
        not finite and positive.
    ConfigurationError
        ``terms`` below 1, an unknown scale, a start of the wrong length, or an ``initial``
        model of other terms or band centre.
    NumericalError
        A start model that is not finite.

    Notes
    -----
    ``scipy.optimize.least_squares`` (trust-region reflective) on the weighted log residuals
    (2) with their analytic Jacobian, within :func:`continuous_bounds`; each start matches
    ``|F|`` to ``|G|`` at the band centre, with unit coefficients and a constant of 0.05.
    """
    w = np.asarray(w, dtype=float)
    g = np.asarray(g, dtype=complex)
    if w.ndim != 1 or w.shape != g.shape or w.size < 2 * terms + 3:
        raise InputDataError(f"need matching 1-D frequencies and response with at least "
                             f"{2 * terms + 3} lines for a {terms}-term model")
    if terms < 1:
        raise ConfigurationError(f"terms {terms} must be ≥ 1")
    if scale not in ("known", "estimated"):
        raise ConfigurationError(f"scale {scale!r} is not 'known' or 'estimated'")
    omega0 = float(np.exp(np.mean(np.log(w))))
    res = _Residuals(w / omega0, g, _weights(g, magnitude_std, "magnitude_std"),
                     _weights(g, phase_std, "phase_std"), terms)
    n_res = 2 * w.size
    if initial is not None:
        if initial.terms != terms or not np.isclose(initial.omega0, omega0):
            raise ConfigurationError("initial model has other terms or another band centre")
        theta, chi2 = _solve(res, initial.params, max_order, max_nfev)
        return _model(theta, chi2, terms, omega0, n_res, scale)
    gain = float(np.exp(np.interp(0.0, np.log(w / omega0), np.log(np.abs(g)))))
    if starts is None:
        base = [0.25, 0.5, 0.75, 1.0] if terms == 1 else [0.25, 0.5, 1.0, 1.75]
        starts = [[a] for a in base] if terms == 1 else [
            [a, b] for a in base for b in base if b > a]
    best: tuple[np.ndarray, float] | None = None
    for alphas in starts:
        if len(alphas) != terms:
            raise ConfigurationError(f"start {alphas} does not have {terms} orders")
        theta, chi2 = _solve(res, _start(res, alphas, gain), max_order, max_nfev)
        if best is None or chi2 < best[1]:
            best = (theta, chi2)
    assert best is not None
    return _model(best[0], best[1], terms, omega0, n_res, scale)


def _grid_starts(fit, terms: int) -> list[list[float]]:
    """Start orders from a grid :class:`FitResult`: its dominant and top-share orders."""
    present = [(s, a) for s, a in zip(fit.shares, fit.orders, strict=True) if s > 0 and a > 0]
    present.sort(reverse=True)
    tops = [a for _, a in present[:3]] or [0.5]
    singles = sorted({float(fit.dominant_order) if fit.dominant_order > 0 else tops[0],
                      *tops, float(np.clip(fit.mean_order, 0.05, None))})
    if terms == 1:
        return [[a] for a in singles]
    pairs = set()
    for a in singles:
        for b in sorted(set(tops) | {1.0, 2.0}):
            if b > a + 0.05:
                pairs.add((a, b))
            elif a > b + 0.05:
                pairs.add((b, a))
    return [list(p) for p in sorted(pairs)]


def fit_continuous_orders(w: np.ndarray, g: np.ndarray,
                          magnitude_std: np.ndarray | float | None = None,
                          phase_std: np.ndarray | float | None = None,
                          grid_fit=None, terms: Sequence[int] = (1, 2), criterion: str = "bic",
                          scale: str = "estimated", max_order: float = 2.5,
                          initial: Sequence[ContinuousModel] | None = None) -> ContinuousFit:
    """Fit the one- and two-term models (1) and select by ``criterion`` ("aic" or "bic").

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    magnitude_std, phase_std
        Per-line relative magnitude 1-σ ``σ_m,i`` and phase 1-σ ``σ_φ,i`` (rad), finite and
        positive (a scalar for all lines); None: all lines weigh equally.
    grid_fit
        A :class:`~fracmon_ros.core.identification.fit.FitResult` of the same data: its
        dominant and top-share orders seed the starts; None: a fixed set of starts.
    terms
        The numbers of terms fitted.
    criterion
        ``"aic"`` or ``"bic"``.
    scale
        ``"known"`` or ``"estimated"`` noise scale of the criteria.
    max_order
        Highest order.
    initial
        Models of a previous fit on the same lines (e.g. the baseline): single warm starts
        instead, for the terms they have — the path for bootstrap replicates.

    Returns
    -------
    ContinuousFit
        Every model and the one of least criterion.

    Raises
    ------
    ConfigurationError
        An unknown criterion, or a setting :func:`fit_continuous_model` refuses.
    InputDataError, NumericalError
        As :func:`fit_continuous_model`.

    Notes
    -----
    The criteria of the module docstring (Burnham & Anderson 2002, §2.2; Schwarz 1978):
    ``AIC = χ² + 2p``, ``BIC = χ² + p ln n_r`` with a known scale, ``n_r ln(χ²/n_r)`` in
    place of ``χ²`` with an estimated one (``n_r = 2K``, ``p = 2n + 2``).
    """
    if criterion not in ("aic", "bic"):
        raise ConfigurationError(f"criterion {criterion!r} is not 'aic' or 'bic'")
    terms = tuple(sorted(set(int(t) for t in terms)))
    warm = {m.terms: m for m in (initial or ())}
    models = []
    for n in terms:
        if n in warm:
            models.append(fit_continuous_model(w, g, n, magnitude_std, phase_std,
                                               initial=warm[n], max_order=max_order,
                                               scale=scale))
            continue
        starts = _grid_starts(grid_fit, n) if grid_fit is not None else None
        models.append(fit_continuous_model(w, g, n, magnitude_std, phase_std, starts=starts,
                                           max_order=max_order, scale=scale))
    key = (lambda m: m.aic) if criterion == "aic" else (lambda m: m.bic)
    selected = min(models, key=key)
    return ContinuousFit(tuple(models), selected, criterion, scale)
