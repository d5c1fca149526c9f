"""Orders and fractional models as text: ``2/3``, ``562 / (s^(11/6) + … + 10)``.

An order is written as the fraction it is (denominator at most ``max_denominator``, within 1e-9)
and otherwise as a decimal of ``digits`` significant digits.  The dissertation's tables and the
alerts use denominators up to 12 (the 1/6 grid and its halves and thirds; an order of the 0.01
grid such as 0.22 stays a decimal); the identifier's model text uses 100, so that every order of
a 0.01 grid is written exactly.  A model ``Σ_l b_l s^β_l / Σ_k a_k s^α_k`` is written highest
order first, coefficients with 4 significant digits, zero terms omitted, a unit coefficient
dropped (Leyden 2018, ch. 4, Tables 4.1–4.4).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Protocol

import numpy as np

__all__ = ["format_order", "format_polynomial", "format_transfer_function", "FractionalModel"]

TABLE_DENOMINATOR = 12
"""Largest denominator written as a fraction in tables and alerts."""
MODEL_DENOMINATOR = 100
"""Largest denominator written as a fraction in the identifier's model text."""


class FractionalModel(Protocol):
    """Anything with the orders and coefficients of ``N(s)/D(s)`` (e.g. a ``FitResult``).

    Attributes
    ----------
    orders, coefficients
        The denominator's ``α_k`` and ``a_k``.
    numerator_orders, numerator_coefficients
        The numerator's ``β_l`` and ``b_l``.
    """

    orders: np.ndarray
    coefficients: np.ndarray
    numerator_orders: np.ndarray
    numerator_coefficients: np.ndarray


def format_order(alpha: float, max_denominator: int = TABLE_DENOMINATOR, digits: int = 4) -> str:
    """``alpha`` as a fraction with denominator ≤ ``max_denominator`` when it is one (``2/3``,
    ``1``), else with ``digits`` significant digits (``0.22``).

    Parameters
    ----------
    alpha
        The order.
    max_denominator
        Largest denominator written as a fraction.
    digits
        Significant digits of a decimal.

    Returns
    -------
    str
        The fraction when it is within 1e-9 of ``alpha``, else the decimal.
    """
    value = float(alpha)
    frac = Fraction(value).limit_denominator(max_denominator)
    if abs(float(frac) - value) < 1e-9:
        return str(frac.numerator) if frac.denominator == 1 else \
            f"{frac.numerator}/{frac.denominator}"
    return f"{value:.{digits}g}"


def format_polynomial(orders: np.ndarray, coefficients: np.ndarray,
                      max_denominator: int = TABLE_DENOMINATOR, digits: int = 4
                      ) -> tuple[str, int]:
    """``Σ c_k s^α_k`` as text, highest order first, and the number of terms written.

    Parameters
    ----------
    orders, coefficients
        ``α_k`` and ``c_k``.
    max_denominator, digits
        How the orders are written (:func:`format_order`); coefficients have 4 significant
        digits.

    Returns
    -------
    tuple
        The text (``"0"`` when every coefficient is zero; zero terms omitted, a unit
        coefficient dropped) and the number of terms written.
    """
    terms: list[str] = []
    for alpha, c in sorted(zip(np.asarray(orders, dtype=float),
                               np.asarray(coefficients, dtype=float), strict=True),
                           key=lambda t: -t[0]):
        if c == 0:
            continue
        mag = f"{abs(c):.4g}"
        if alpha == 0:
            body = mag
        else:
            power = "s" if alpha == 1 else \
                f"s^({format_order(alpha, max_denominator, digits)})"
            body = power if mag == "1" else f"{mag} {power}"
        sign = "-" if c < 0 else "+"
        terms.append(f"{sign} {body}" if terms else (f"-{body}" if c < 0 else body))
    return (" ".join(terms) if terms else "0"), len(terms)


def format_transfer_function(model: FractionalModel, max_denominator: int = MODEL_DENOMINATOR,
                             digits: int = 6) -> str:
    """``N(s) / (D(s))``, e.g. ``562 / (s^(11/6) + … + 10)``; a numerator of several terms in
    parentheses.  The defaults are those of the identifier's model text.

    Parameters
    ----------
    model
        The model.
    max_denominator, digits
        How the orders are written (:func:`format_order`).

    Returns
    -------
    str
    """
    num, count = format_polynomial(model.numerator_orders, model.numerator_coefficients,
                                   max_denominator, digits)
    den, _ = format_polynomial(model.orders, model.coefficients, max_denominator, digits)
    return f"{f'({num})' if count > 1 else num} / ({den})"
