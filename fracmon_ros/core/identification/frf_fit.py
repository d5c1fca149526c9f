"""Identify the fractional model from anyone's frequency-response data (Leyden 2018, ch. 4).

:func:`identify_frf` is the public entry point for measured data ``G(jω_i) = X/F``: it checks
the points (finite, ``ω > 0``, no frequency twice, enough points for the grid) and fits model
(4.1) by minimising J (eq. 4.2) with :func:`~.fit.fit_fractional_model`, the fit the command
line, the identifier node and the dissertation's tables use.

Measured data (``numerator_orders`` None, the default) get the structure chosen by
:func:`~.structure.select_structure` (nested numerators, BIC) and, unless ``robust`` is False,
robust re-weighting of wild lines (:mod:`.robust`); a ``coherence`` per line weights the lines.
Given ``numerator_orders`` (the dissertation's ``(0,)`` for the network cases) the fit is the
plain one of eq. (4.2), unweighted unless ``coherence`` or ``robust`` ask otherwise.

Enough points: each frequency gives two real equations (real and imaginary part of
``F(jω_i) = G(jω_i)``); with fewer equations than the coefficients solved for at once the fit
interpolates the points instead of identifying an order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from fracmon_ros.core.errors import InputDataError
from fracmon_ros.core.identification.fit import (
    FitResult,
    check_frequency_response,
    fit_fractional_model,
    order_grid,
    parse_order,
    value_range_problem,
)
from fracmon_ros.core.identification.robust import (
    ROBUST_ITERATIONS,
    coherence_weights,
    huber_weights,
)
from fracmon_ros.core.identification.structure import numerator_ladder, select_structure

__all__ = ["WORKING_SET", "default_max_order", "coefficient_count", "identify_frf"]

WORKING_SET = 40
"""Grids with more orders are fitted on a working set (``fit_fractional_model``'s
``working_set_above``): at most this many denominator coefficients are solved for at once."""

_FINE = Fraction(1, 100)


def default_max_order(resolution: str | float | Fraction) -> str:
    """Highest grid order when none is given: 2.2 at resolution 0.01, else 13/6 (ch. 4).

    Parameters
    ----------
    resolution
        The grid step.

    Returns
    -------
    str
        ``"2.2"`` or ``"13/6"``.

    Raises
    ------
    ConfigurationError
        A resolution that is no order.
    """
    return "2.2" if parse_order(resolution) == _FINE else "13/6"


def coefficient_count(resolution: str | float | Fraction, max_order: str | float | Fraction,
                      numerator_orders: Sequence[float]) -> int:
    """Coefficients solved for at once: the numerator's plus the grid's, at most
    :data:`WORKING_SET` of those.

    Parameters
    ----------
    resolution, max_order
        The order grid.
    numerator_orders
        The numerator's orders.

    Returns
    -------
    int

    Raises
    ------
    ConfigurationError
        An invalid grid.
    """
    return len(numerator_orders) + min(order_grid(resolution, max_order).size, WORKING_SET)


def identify_frf(omega: np.ndarray, response: np.ndarray,
                 resolution: str | float | Fraction = Fraction(1, 6),
                 max_order: str | float | Fraction | None = None,
                 numerator_orders: Sequence[float] | None = None,
                 tie_ratio: float = 0.8, coherence: np.ndarray | None = None,
                 robust: bool | None = None) -> FitResult:
    """Fit model (4.1) to the complex response ``response`` (X/F) at ``omega`` (rad/s).

    Parameters
    ----------
    omega, response
        Frequencies (rad/s) and the complex response X/F; the points may come in any order.
    resolution, max_order
        The order grid; ``max_order`` None is :func:`default_max_order`.
    numerator_orders
        The numerator's orders; None chooses them (:func:`~.structure.select_structure`).
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.
    coherence
        One coherence per point, in [0, 1]: the lines are weighted by it
        (:func:`~.robust.coherence_weights`); None: unweighted.
    robust
        Robust re-weighting of wild lines (:mod:`.robust`); None: exactly when
        ``numerator_orders`` is None.

    Returns
    -------
    FitResult
        Its ``extra`` holds ``structure`` (when chosen) and ``down_weighted`` (robust: the
        lines whose weight was cut, with ω and weight).

    Raises
    ------
    InputDataError
        Naming the first bad point (non-finite, ``ω ≤ 0``, ``G = 0``, values out of range, a
        frequency twice, a coherence outside [0, 1]), a coherence of 0 at all but one line, or
        the shortfall of points: fewer than half as many points as coefficients solved for at
        once (:func:`coefficient_count`).
    ConfigurationError
        An invalid order grid.

    Notes
    -----
    Minimises J (eq. 4.2 of Leyden 2018) by :func:`~.fit.fit_fractional_model`.  Robust
    re-weighting is IRLS with :func:`~.robust.huber_weights` of the relative errors, refitting
    the chosen structure until the set of down-weighted lines repeats (at most
    ``ROBUST_ITERATIONS`` times).
    """
    w = np.asarray(omega, dtype=float)
    g = np.asarray(response, dtype=complex)
    if w.ndim == 1 and w.shape == g.shape:
        _check_points(w, g)
    w, g = check_frequency_response(w, g)
    base = _coherence(omega, coherence)
    top = default_max_order(resolution) if max_order is None else max_order
    ladder = numerator_ladder(resolution, top) if numerator_orders is None else \
        [tuple(float(b) for b in numerator_orders)]
    unknowns = coefficient_count(resolution, top, ladder[0])
    if 2 * w.size < unknowns:
        raise InputDataError(
            f"{w.size} frequencies give {2 * w.size} real equations for {unknowns} coefficients "
            f"(grid {resolution} up to {top}, {len(ladder[0])} numerator order(s)); "
            f"need {math.ceil(unknowns / 2)} frequencies or more, or a coarser resolution")
    # structures with more coefficients than real equations are not tried
    ladder = [num for num in ladder if coefficient_count(resolution, top, num) <= 2 * w.size]

    def fit_one(num: tuple[float, ...], starts: list[FitResult],
                weights: np.ndarray | None = base) -> FitResult:
        return fit_fractional_model(w, g, resolution=resolution, max_order=top,
                                    numerator_orders=num, tie_ratio=tie_ratio,
                                    working_set_above=WORKING_SET, weights=weights, starts=starts)

    fit = select_structure(fit_one, ladder, w.size) if numerator_orders is None else \
        fit_one(ladder[0], [])
    if numerator_orders is None if robust is None else robust:
        fit = _robust(fit, w, g, base, fit_one)
    return fit


def _coherence(omega: np.ndarray, coherence: np.ndarray | None) -> np.ndarray | None:
    """Coherence weights (:func:`~.robust.coherence_weights`) in frequency order, or None."""
    if coherence is None:
        return None
    gamma2 = np.asarray(coherence, dtype=float)
    if gamma2.shape != np.shape(omega):
        raise InputDataError(f"coherence ({gamma2.shape}) must have one value per frequency")
    for i, c in enumerate(gamma2):
        if not (math.isfinite(c) and 0.0 <= c <= 1.0):
            raise InputDataError(f"point {i}: coherence {c:g} must lie in [0, 1]")
    weights = coherence_weights(gamma2[np.argsort(np.asarray(omega, dtype=float))])
    if np.count_nonzero(weights) < 2:
        raise InputDataError("coherence is 0 at all but one frequency: nothing to fit")
    return weights


def _robust(fit: FitResult, w: np.ndarray, g: np.ndarray, base: np.ndarray | None,
            fit_one) -> FitResult:
    """IRLS with :func:`~.robust.huber_weights` on the fit's structure (module :mod:`.robust`)."""
    prior = np.ones(w.size) if base is None else base
    extra = dict(fit.extra)
    seen: frozenset[int] = frozenset()
    cut = np.ones(w.size)
    for _ in range(ROBUST_ITERATIONS):
        errors = np.abs(fit.evaluate(w) - g) / np.abs(g)
        used = prior > 0
        cut = np.ones(w.size)
        cut[used] = huber_weights(errors[used])
        down = frozenset(np.flatnonzero(cut < 1).tolist())
        if not down or down == seen:
            break
        fit = fit_one(tuple(fit.numerator_orders), [fit], prior * cut)
        seen = down
    fit.extra = extra | {k: v for k, v in fit.extra.items() if k != "structure"}
    fit.extra["down_weighted"] = [
        {"omega": float(w[i]), "weight": float(cut[i])} for i in sorted(seen)]
    return fit


def _check_points(w: np.ndarray, g: np.ndarray) -> None:
    """InputDataError naming the first unusable point (index from 0) or repeated frequency."""
    for i, (wi, gi) in enumerate(zip(w, g, strict=True)):
        if not (math.isfinite(wi) and wi > 0):
            raise InputDataError(f"point {i}: frequency {wi:g} must be finite and positive "
                                 "(rad/s)")
        if not np.isfinite(gi) or gi == 0:
            raise InputDataError(f"point {i}: response {gi:g} must be finite and non-zero")
    problem = value_range_problem(w, g)
    if problem is not None:
        raise InputDataError(problem[1])
    order = np.argsort(w, kind="stable")
    same = np.flatnonzero(np.diff(w[order]) == 0)
    if same.size:
        first, second = sorted(order[same[0]:same[0] + 2])
        raise InputDataError(f"point {second}: frequency {w[second]:g} rad/s already at point "
                             f"{first}")
