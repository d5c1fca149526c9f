"""Identification methods a user would pick instead of ours, on the same data (ch. 4).

All methods fit a model with a constant numerator over a denominator of fractional powers,

    F(s) = N(s) / D(s),   N(s) = Σ_{l=0..m} b_l s^{β_l},   D(s) = Σ_{k=0..n} a_k s^{α_k},        (1)

to frequency-response samples ``G_i = G(jω_i)``, and are scored with the dissertation's error

    J = Σ_i |F(jω_i) − G_i| / |G_i|                                                          (2)

(:func:`fracmon_ros.core.identification.fit.cost_j`), whatever they minimise themselves.

Levy (Levy, IRE Trans. Automatic Control 4, 1959; extended to commensurate fractional orders by
Valério & Sá da Costa, "Levy's identification method extended to commensurate fractional order
transfer functions", ENOC 2005; this is the ``'l'`` method of FOMCON's
``ffid``, which calls the NINTEGER toolbox).  Orders are multiples of a commensurate order ``q``:
``α_k = k q`` (k = 0 … n), ``β_l = l q`` (l = 0 … m), with the denominator's constant term fixed,
``a_0 = 1``.  Multiplying the output error by ``D`` makes it linear in the coefficients,

    min Σ_i W_i |N(jω_i) − G_i D(jω_i)|²,                                                     (3)

a linear least-squares problem; Levy's method has ``W_i = 1``.  NINTEGER solves the normal
equations; we solve the same problem by ``lstsq`` on the stacked real and imaginary parts with
equilibrated columns (the same minimiser, better conditioned).

Vinagre's weighted variant (Vinagre, Podlubny, Hernández & Feliu, "Some approximations of
fractional order operators used in control theory and applications", FCAA 3, 2000; the ``'v'``
method of ``ffid``, FOMCON's default) uses (3) with the trapezoidal weights NINTEGER applies to
correct Levy's high-frequency bias,

    W_1 = (ω_2 − ω_1)/(2ω_1²),   W_i = (ω_{i+1} − ω_{i−1})/(2ω_i²),
    W_n = (ω_n − ω_{n−1})/(2ω_n²),                                                            (4)

Linear minimax (Oustaloup's linear identification by minimax, the method the dissertation's
chapter 4 started from; Oustaloup, *La dérivation non entière*, Hermès, 1995).  With
``F = K₀ / ((jω)^{d₀} A(jω))`` the linearised error is
``e_i = (jω_i)^{d₀} A(jω_i)(F_i − G_i)/K₀ = 1 − D(jω_i) G_i`` with ``D = (jω)^{d₀}A/K₀``: the
lowest order ``d₀`` and the gain are absorbed into the denominator's coefficients on the order
grid, and the numerator is fixed to 1.  We solve

    min t   subject to   −t ≤ Re e_i ≤ t,   −t ≤ Im e_i ≤ t   (all i),   a_k ≥ 0,            (5)

a linear programme (``scipy.optimize.linprog``, HiGHS); the bounds ``a_k ≥ 0`` are those of our
own fit, so both search the same model set.

Integer-order fit: our J-minimising SQP
(:func:`~fracmon_ros.core.identification.fit.fit_fractional_model`) restricted to the orders
0, 1, 2, 3, 4 — the
classical rational model with a constant numerator, fitted by the same criterion, so the only
difference from our fit is the order grid.

Every result is reported like ours: coefficients scaled so the highest order present in the
denominator has coefficient 1, shares ``|a_k| / Σ|a_k|`` (absolute values: the least-squares
methods may return negative coefficients), dominant order(s) = largest share and those within
``tie_ratio`` of it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from fractions import Fraction

import numpy as np
from scipy.optimize import linprog

from fracmon_ros.core.errors import ConfigurationError, InputDataError, NumericalError
from fracmon_ros.core.identification.fit import (
    FitResult,
    check_frequency_response,
    cost_j,
    fit_fractional_model,
    order_grid,
    parse_order,
)
from fracmon_ros.core.identification.formatting import TABLE_DENOMINATOR, format_transfer_function

__all__ = ["LinearFit", "levy_fit", "vinagre_fit", "vinagre_weights", "minimax_lp_fit",
           "integer_order_fit", "from_fit_result", "commensurate_orders", "METHODS",
           "normalised_dominant"]

METHODS = ("ours", "levy", "vinagre", "minimax", "integer")
"""Method keys in the order the comparison tables show them."""


@dataclass
class LinearFit(FitResult):
    """A comparison method's fit of eq. (1): a
    :class:`~fracmon_ros.core.identification.fit.FitResult` that also names its ``method`` (the
    chapter-4 tables are keyed by it).  The linear methods do not normalise the frequency, so
    their ``omega0`` is 1 and their shares are the coefficients' sizes at 1 rad/s.

    Attributes
    ----------
    method
        The method's key (:data:`METHODS`).

    Notes
    -----
    The other attributes are those of
    :class:`~fracmon_ros.core.identification.fit.FitResult`.
    """

    method: str = ""

    def transfer_function(self) -> str:
        """The model as text in the tables' style, e.g. ``562 / (s^(11/6) + … + 10)``.

        Returns
        -------
        str
        """
        return format_transfer_function(self, TABLE_DENOMINATOR, 4)


def normalised_dominant(orders: np.ndarray, coefficients: np.ndarray, omega0: float,
                        tie_ratio: float = 0.8) -> list[float]:
    """Dominant order(s) by the shares ``|a_k| ω₀^{α_k} / Σ`` — the terms' sizes at the band
    centre ``ω₀`` instead of at 1 rad/s (the dissertation's shares use 1 rad/s).

    Parameters
    ----------
    orders, coefficients
        The denominator's orders and coefficients.
    omega0
        The band centre ``ω₀`` (rad/s).
    tie_ratio
        Orders whose size is within this ratio of the largest are dominant too.

    Returns
    -------
    list of float
        The dominant orders, largest size first.

    Raises
    ------
    NumericalError
        All coefficients zero.
    """
    size = np.abs(np.asarray(coefficients, float)) * float(omega0) ** np.asarray(orders, float)
    top = size.max()
    if not top > 0:
        raise NumericalError("all coefficients are zero")
    return [float(orders[i]) for i in np.argsort(-size, kind="stable")
            if size[i] >= tie_ratio * top]


def _summarise(method: str, orders: np.ndarray, den: np.ndarray, num_orders: np.ndarray,
               num: np.ndarray, w: np.ndarray, g: np.ndarray, tie_ratio: float,
               extra: dict | None = None) -> LinearFit:
    """Scale (highest present denominator order → 1), compute J, shares and dominant orders."""
    den = np.asarray(den, dtype=float).copy()
    num = np.asarray(num, dtype=float).copy()
    present = np.flatnonzero(den != 0)
    if present.size == 0:
        raise NumericalError(f"{method}: the fitted denominator is identically zero")
    scale = den[present[-1]]
    den, num = den / scale, num / scale
    magnitude = np.abs(den)
    shares = magnitude / magnitude.sum()
    top = float(shares.max())
    ranked = [int(i) for i in np.argsort(-shares, kind="stable") if shares[i] >= tie_ratio * top]
    fit = LinearFit(method=method, orders=np.asarray(orders, float), coefficients=den,
                    numerator=float(num[0]), numerator_orders=np.asarray(num_orders, float),
                    numerator_coefficients=num, J=0.0, shares=shares,
                    dominant_order=float(orders[ranked[0]]),
                    dominant_orders=[float(orders[i]) for i in ranked], frequencies=w,
                    response=g, omega0=1.0, extra=extra or {})
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        model = fit.evaluate(w)
    fit.J = cost_j(model, g) if np.all(np.isfinite(model)) else float("inf")
    return fit


def commensurate_orders(q: str | float | Fraction, n: int) -> np.ndarray:
    """``0, q, 2q, … n q`` computed from the exact fraction ``q``.

    Parameters
    ----------
    q
        Commensurate order (an exact fraction, or text like ``"1/6"``), > 0.
    n
        Highest multiple (a whole number ≥ 1).

    Returns
    -------
    ndarray
        ``n + 1`` orders.

    Raises
    ------
    ConfigurationError
        ``n`` not a whole number ≥ 1, or ``q`` not a positive order.
    """
    if int(n) != n or n < 1:
        raise ConfigurationError(
            f"n = {n} must be a whole number ≥ 1 (denominator terms above order 0)")
    frac = parse_order(q)
    if frac <= 0:
        raise ConfigurationError(f"commensurate order q = {q} must be positive")
    return np.array([float(k * frac) for k in range(int(n) + 1)])


def vinagre_weights(w: np.ndarray) -> np.ndarray:
    """Eq. (4): trapezoidal frequency steps over ``2ω²`` (NINTEGER ``levy`` with weights on).

    Parameters
    ----------
    w
        Sorted frequencies (rad/s).

    Returns
    -------
    ndarray
        One weight per frequency.

    Raises
    ------
    InputDataError
        Fewer than two frequencies.
    """
    w = np.asarray(w, dtype=float)
    if w.size < 2:
        raise InputDataError("Vinagre's weights need at least two frequencies")
    step = np.empty_like(w)
    step[0] = w[1] - w[0]
    step[-1] = w[-1] - w[-2]
    step[1:-1] = w[2:] - w[:-2]
    return step / 2.0 / w**2


def _weighted_levy(method: str, w: np.ndarray, g: np.ndarray, q: str | float | Fraction, n: int,
                   m: int, weighting: Callable[[np.ndarray], np.ndarray],
                   tie_ratio: float) -> LinearFit:
    """Eq. (3) with the weights ``weighting(ω)`` on the sorted frequencies."""
    w, g = check_frequency_response(w, g)
    weights = weighting(w)
    if int(m) != m or m < 0:
        raise ConfigurationError(
            f"m = {m} must be a whole number ≥ 0 (numerator terms above order 0)")
    den_orders = commensurate_orders(q, n)
    num_orders = commensurate_orders(q, max(m, 1))[: m + 1]
    s = 1j * w
    # unknowns θ = [b_0 … b_m, a_1 … a_n];  residual r = N − G D = Σ b_l s^β_l − G Σ a_k s^α_k − G
    cols = np.hstack([np.power.outer(s, num_orders),
                      -g[:, None] * np.power.outer(s, den_orders[1:])])
    rhs = g.copy()
    root_w = np.sqrt(weights)
    cols = cols * root_w[:, None]
    rhs = rhs * root_w
    real_cols = np.vstack([cols.real, cols.imag])
    real_rhs = np.concatenate([rhs.real, rhs.imag])
    norms = np.linalg.norm(real_cols, axis=0)
    norms[norms == 0] = 1.0
    theta, *_ = np.linalg.lstsq(real_cols / norms, real_rhs, rcond=None)
    theta = theta / norms
    num = theta[: m + 1]
    den = np.concatenate([[1.0], theta[m + 1:]])
    linear_cost = float(np.sum(weights * np.abs(np.power.outer(s, num_orders) @ num
                                                - g * (np.power.outer(s, den_orders) @ den))**2))
    return _summarise(method, den_orders, den, num_orders, num, w, g, tie_ratio,
                      {"q": float(parse_order(q)), "n": n, "m": m, "linear_cost": linear_cost})


def levy_fit(w: np.ndarray, g: np.ndarray, q: str | float | Fraction = Fraction(1, 6),
             n: int = 13, m: int = 0, tie_ratio: float = 0.8) -> LinearFit:
    """Levy's method, eq. (3) with ``W_i = 1``: orders ``kq`` (k ≤ n) over ``lq`` (l ≤ m).

    The defaults (q = 1/6, n = 13, m = 0) give the model set of our fit (orders 0 … 13/6 over a
    constant numerator).

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    q
        Commensurate order (an exact fraction, or text like ``"1/6"``).
    n, m
        Denominator terms ``kq`` (k = 0 … n, n ≥ 1) and numerator terms ``lq`` (l = 0 … m).
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.

    Returns
    -------
    LinearFit
        ``extra`` holds ``q``, ``n``, ``m`` and the minimised ``linear_cost`` of eq. (3).

    Raises
    ------
    InputDataError
        An unusable frequency response.
    ConfigurationError
        ``n``, ``m`` or ``q`` out of range.
    NumericalError
        A fitted denominator that is identically zero.

    Notes
    -----
    Levy 1959, extended to commensurate orders by Valério & Sá da Costa 2005 (module
    docstring): eq. (3) solved by ``lstsq`` on the stacked real and imaginary parts with
    equilibrated columns, ``a_0 = 1``.
    """
    return _weighted_levy("levy", w, g, q, n, m, np.ones_like, tie_ratio)


def vinagre_fit(w: np.ndarray, g: np.ndarray, q: str | float | Fraction = Fraction(1, 6),
                n: int = 13, m: int = 0, tie_ratio: float = 0.8) -> LinearFit:
    """Vinagre's weighted Levy method: eq. (3) with the weights (4).

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    q
        Commensurate order (an exact fraction, or text like ``"1/6"``).
    n, m
        Denominator terms ``kq`` (k = 0 … n, n ≥ 1) and numerator terms ``lq`` (l = 0 … m).
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.

    Returns
    -------
    LinearFit
        ``extra`` holds ``q``, ``n``, ``m`` and the minimised ``linear_cost`` of eq. (3).

    Raises
    ------
    InputDataError
        An unusable frequency response (or fewer than two frequencies).
    ConfigurationError
        ``n``, ``m`` or ``q`` out of range.
    NumericalError
        A fitted denominator that is identically zero.

    Notes
    -----
    Vinagre, Podlubny, Hernández & Feliu 2000 (module docstring): the trapezoidal weights
    correct Levy's high-frequency bias.
    """
    return _weighted_levy("vinagre", w, g, q, n, m, vinagre_weights, tie_ratio)


def minimax_lp_fit(w: np.ndarray, g: np.ndarray, orders: Sequence[float] | None = None,
                   resolution: str | float | Fraction = Fraction(1, 6),
                   max_order: str | float | Fraction = Fraction(13, 6),
                   nonnegative: bool = True, tie_ratio: float = 0.8) -> LinearFit:
    """Oustaloup's linear minimax fit, the LP (5), on ``orders`` (default the 1/6 grid to 13/6).

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    orders
        The denominator's orders; None: the grid of ``resolution`` up to ``max_order``.
    resolution, max_order
        The default grid.
    nonnegative
        Bound ``a_k ≥ 0`` (as our own fit).
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.

    Returns
    -------
    LinearFit
        The model ``1 / Σ a_k s^{α_k}`` (scaled for reporting); ``extra["t"]`` is the optimal
        largest real or imaginary part of the linearised error.

    Raises
    ------
    InputDataError
        An unusable frequency response.
    ConfigurationError
        An empty order list or an invalid grid.
    NumericalError
        The LP fails, or its denominator is identically zero.

    Notes
    -----
    Oustaloup 1995 (module docstring): ``e_i = 1 − D(jω_i) G_i`` with the lowest order and the
    gain absorbed into ``D``; the LP (5) is solved by ``scipy.optimize.linprog`` (HiGHS) on
    columns scaled to unit largest entry.
    """
    w, g = check_frequency_response(w, g)
    alphas = order_grid(resolution, max_order) if orders is None else np.asarray(orders, float)
    if alphas.ndim != 1 or alphas.size == 0:
        raise ConfigurationError("orders must be a non-empty 1-D list of orders")
    s = 1j * w
    cols = g[:, None] * np.power.outer(s, alphas)          # e_i = 1 − cols @ a
    real_part, imag_part = cols.real, cols.imag
    scale = np.maximum(np.abs(real_part).max(axis=0), np.abs(imag_part).max(axis=0))
    scale[scale == 0] = 1.0
    real_part, imag_part = real_part / scale, imag_part / scale
    nf, na = cols.shape
    ones = np.ones((nf, 1))
    # variables x = [â (na), t];  Re e = 1 − R â,  Im e = −I â
    a_ub = np.vstack([
        np.hstack([-real_part, -ones]),    #  1 − R â ≤ t   →  −R â − t ≤ −1
        np.hstack([real_part, -ones]),     # −(1 − R â) ≤ t →   R â − t ≤ 1
        np.hstack([-imag_part, -ones]),    # −I â ≤ t
        np.hstack([imag_part, -ones]),     #  I â ≤ t
    ])
    b_ub = np.concatenate([-np.ones(nf), np.ones(nf), np.zeros(nf), np.zeros(nf)])
    cost = np.zeros(na + 1)
    cost[-1] = 1.0
    lower = 0.0 if nonnegative else None
    bounds = [(lower, None)] * na + [(0.0, None)]
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:
        raise NumericalError(f"minimax LP failed: {res.message}")
    a = res.x[:na] / scale
    return _summarise("minimax", alphas, a, np.array([0.0]), np.array([1.0]), w, g, tie_ratio,
                      {"t": float(res.x[-1])})


def from_fit_result(fit: FitResult, method: str = "ours") -> LinearFit:
    """Our :class:`~fracmon_ros.core.identification.fit.FitResult` named by ``method``.

    Parameters
    ----------
    fit
        The fit.
    method
        Its key (:data:`METHODS`).

    Returns
    -------
    LinearFit
        Every field of ``fit``, and ``method``.
    """
    return LinearFit(**{f.name: getattr(fit, f.name) for f in fields(FitResult)}, method=method)


def integer_order_fit(w: np.ndarray, g: np.ndarray, max_order: int = 4,
                      tie_ratio: float = 0.8) -> LinearFit:
    """Integer orders 0 … ``max_order`` over a constant, by our J-minimising SQP.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    max_order
        Highest integer order (≥ 1).
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.

    Returns
    -------
    LinearFit
        :func:`~fracmon_ros.core.identification.fit.fit_fractional_model` on the orders
        ``0, 1, …, max_order``, named ``"integer"``.

    Raises
    ------
    ConfigurationError
        ``max_order`` not a whole number ≥ 1.
    InputDataError
        An unusable frequency response.
    """
    if int(max_order) != max_order or max_order < 1:
        raise ConfigurationError(f"max_order = {max_order} must be a whole number ≥ 1")
    fit = fit_fractional_model(w, g, orders=np.arange(int(max_order) + 1, dtype=float),
                               tie_ratio=tie_ratio)
    return from_fit_result(fit, "integer")
