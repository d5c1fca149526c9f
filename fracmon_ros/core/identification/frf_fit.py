"""Identify the fractional model from anyone's frequency-response data (Leyden 2018, ch. 4).

:func:`identify_frf` is the public entry point for measured data ``G(jω_i) = X/F``: it checks
the points (finite, ``ω > 0``, no frequency twice, enough points for the grid) and fits model
(4.1) by minimising J (eq. 4.2) with :func:`~.fit.fit_fractional_model`, the fit the command
line, the identifier node and the dissertation's tables use.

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
)

__all__ = ["WORKING_SET", "default_max_order", "coefficient_count", "identify_frf"]

WORKING_SET = 40
"""Grids with more orders are fitted on a working set (``fit_fractional_model``'s
``working_set_above``): at most this many denominator coefficients are solved for at once."""

_FINE = Fraction(1, 100)


def default_max_order(resolution: str | float | Fraction) -> str:
    """Highest grid order when none is given: 2.2 at resolution 0.01, else 13/6 (ch. 4)."""
    return "2.2" if parse_order(resolution) == _FINE else "13/6"


def coefficient_count(resolution: str | float | Fraction, max_order: str | float | Fraction,
                      numerator_orders: Sequence[float]) -> int:
    """Coefficients solved for at once: the numerator's plus the grid's, at most
    :data:`WORKING_SET` of those."""
    return len(numerator_orders) + min(order_grid(resolution, max_order).size, WORKING_SET)


def identify_frf(omega: np.ndarray, response: np.ndarray,
                 resolution: str | float | Fraction = Fraction(1, 6),
                 max_order: str | float | Fraction | None = None,
                 numerator_orders: Sequence[float] = (0.0,),
                 tie_ratio: float = 0.8) -> FitResult:
    """Fit model (4.1) to the complex response ``response`` (X/F) at ``omega`` (rad/s).

    The points may come in any order; ``max_order`` None is :func:`default_max_order`.  An
    :class:`~fracmon_ros.core.errors.InputDataError` names the first bad point (non-finite,
    ``ω ≤ 0``, ``G = 0``, a frequency twice) or the shortfall of points.
    """
    w = np.asarray(omega, dtype=float)
    g = np.asarray(response, dtype=complex)
    if w.ndim == 1 and w.shape == g.shape:
        _check_points(w, g)
    w, g = check_frequency_response(w, g)
    top = default_max_order(resolution) if max_order is None else max_order
    unknowns = coefficient_count(resolution, top, numerator_orders)
    if 2 * w.size < unknowns:
        raise InputDataError(
            f"{w.size} frequencies give {2 * w.size} real equations for {unknowns} coefficients "
            f"(grid {resolution} up to {top}, {len(numerator_orders)} numerator order(s)); "
            f"need {math.ceil(unknowns / 2)} frequencies or more, or a coarser resolution")
    return fit_fractional_model(w, g, resolution=resolution, max_order=top,
                                numerator_orders=tuple(numerator_orders), tie_ratio=tie_ratio,
                                working_set_above=WORKING_SET)


def _check_points(w: np.ndarray, g: np.ndarray) -> None:
    """InputDataError naming the first unusable point (index from 0) or repeated frequency."""
    for i, (wi, gi) in enumerate(zip(w, g, strict=True)):
        if not (math.isfinite(wi) and wi > 0):
            raise InputDataError(f"point {i}: frequency {wi:g} must be finite and positive "
                                 "(rad/s)")
        if not np.isfinite(gi) or gi == 0:
            raise InputDataError(f"point {i}: response {gi:g} must be finite and non-zero")
    order = np.argsort(w, kind="stable")
    same = np.flatnonzero(np.diff(w[order]) == 0)
    if same.size:
        first, second = sorted(order[same[0]:same[0] + 2])
        raise InputDataError(f"point {second}: frequency {w[second]:g} rad/s already at point "
                             f"{first}")
