"""Choosing the model structure for measured data: numerator orders by an information criterion.

The dissertation's structure (eq. 4.1) has a constant numerator.  Measured spectra (impedances of
electrochemical cells, say) tend to a constant or a power law at both ends of the band, which a
constant over ``Σ d_k s^{α_k}`` cannot follow.  The fit therefore tries the nested numerators

    N(s) = 1 + Σ_{β ∈ B_m} n_β s^β,   B_m = {r_N, 2 r_N, …} ∩ (0, m],   m ∈ NUMERATOR_TOPS,

with ``r_N`` the grid's resolution (at most NUMERATOR_STEP, the 0.1 grid's, so a 0.01 grid does
not give 200 numerator terms) and ``m`` capped by the grid's top order; the denominator is always
the full grid, its terms chosen by the bound-constrained fit and its pruning rule.  Each
structure starts from the convex start and from the finished fit of the smaller one (so ``J``
does not rise along the ladder, beyond the 1 % the pruning allows).  The structure chosen has the
lowest Bayesian information criterion for the L1 cost (Laplace errors; Schwarz 1978):

    BIC = 2n ln(J_u / n) + k ln(2n),

``n`` lines (``2n`` real equations), ``J_u`` the (weighted) cost, ``k`` the coefficients: the
denominator terms present after pruning (the bound-constrained fit chooses them; a term at its
bound 0 is not a free parameter) plus every numerator order of the structure beyond the
constant, present or not (the numerator is the structure on trial, so all of it is charged —
counting only its non-zero terms let noise spread over a few small numerator terms pass).
BIC rather than AIC because measured spectra have 20–100 lines and the BIC's ``ln(2n) ≈ 4–5``
per coefficient rejects coefficients that buy less than a ``ln(2n)/2n`` (≈ 5–10 %) relative
drop of J, where AIC's 2 keeps terms that fit the noise of a short spectrum.  The result's
``extra["structure"]`` lists every structure tried with its J, k and BIC.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction

import numpy as np

from fracmon_ros.core.identification.fit import FitResult, order_grid, parse_order

__all__ = ["NUMERATOR_TOPS", "NUMERATOR_STEP", "bic", "numerator_ladder", "select_structure"]

NUMERATOR_TOPS = (Fraction(0), Fraction(1, 2), Fraction(1), Fraction(3, 2), None)
"""Top numerator orders tried (None: the grid's top order), smallest first."""

NUMERATOR_STEP = Fraction(1, 10)
"""Finest spacing of the numerator orders tried."""


def numerator_ladder(resolution: str | float | Fraction, max_order: str | float | Fraction
                     ) -> list[tuple[float, ...]]:
    """The nested numerator order sets ``B_m`` tried, smallest first (each starts with 0).

    Parameters
    ----------
    resolution, max_order
        The denominator's grid; the numerator's step is the resolution, at least
        :data:`NUMERATOR_STEP` (when that divides ``max_order``).

    Returns
    -------
    list of tuple of float
        One order set per top of :data:`NUMERATOR_TOPS` (capped by ``max_order``), without
        repeats.

    Raises
    ------
    ConfigurationError
        An invalid grid.
    """
    res = max(parse_order(resolution), NUMERATOR_STEP)
    top = parse_order(max_order)
    res = res if (top / res).denominator == 1 else parse_order(resolution)
    orders = order_grid(res, top) if res <= top else np.array([0.0])
    ladder: list[tuple[float, ...]] = []
    for m in NUMERATOR_TOPS:
        cap = float(top if m is None or m > top else m)
        num = tuple(float(x) for x in orders[orders <= cap + 1e-12])
        if num not in ladder:
            ladder.append(num)
    return ladder


def active_terms(fit: FitResult) -> int:
    """``k`` of the BIC: the denominator terms present and every numerator order of the
    structure beyond the constant (module docstring)."""
    return int(np.count_nonzero(fit.coefficients > 0) + fit.numerator_orders.size - 1)


def bic(j: float, lines: int, terms: int) -> float:
    """``2n ln(J/n) + k ln(2n)`` (module docstring); J floored at 1e-300.

    Parameters
    ----------
    j
        The (weighted) cost ``J_u``.
    lines
        ``n``, the number of lines.
    terms
        ``k``, the coefficients charged.

    Returns
    -------
    float

    Notes
    -----
    The Bayesian information criterion for the L1 cost with Laplace errors (Schwarz 1978).
    """
    return 2 * lines * float(np.log(max(j, 1e-300) / lines)) + terms * float(np.log(2 * lines))


def select_structure(fit_one: Callable[[tuple[float, ...], list[FitResult]], FitResult],
                     ladder: list[tuple[float, ...]], lines: int) -> FitResult:
    """Fit every numerator of ``ladder`` and return the fit of lowest BIC.

    Parameters
    ----------
    fit_one
        ``fit_one(numerator_orders, starts)``: the fit of one structure, ``starts`` the
        previous structure's fit (empty for the first).
    ladder
        The numerator order sets (:func:`numerator_ladder`), smallest first.
    lines
        Number of lines ``n``.

    Returns
    -------
    FitResult
        With ``extra["structure"]``: the rule, the chosen structure's summary and every
        candidate's (numerator orders, J, weighted J, k, BIC).
    """
    tried: list[tuple[FitResult, dict]] = []
    previous: list[FitResult] = []
    for num in ladder:
        fit = fit_one(num, previous)
        j = float(fit.extra.get("J_weighted", fit.J))
        k = active_terms(fit)
        tried.append((fit, {"numerator_orders": list(num), "J": fit.J, "J_weighted": j,
                            "terms": k, "bic": bic(j, lines, k)}))
        previous = [fit]
    best, summary = min(tried, key=lambda t: t[1]["bic"])
    best.extra["structure"] = {
        "rule": "BIC = 2n ln(J/n) + k ln(2n), lowest wins",
        "chosen": summary,
        "candidates": [s for _, s in tried],
    }
    return best
