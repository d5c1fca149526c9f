"""Padé approximants of the fractional power ``s^q`` for realisable PD^q control.

The fractional operator ``s^q`` has no finite-dimensional realisation; near a
real expansion point ``s0 > 0`` it is replaced by the diagonal ``[n/n]`` Padé
approximant of its Taylor series (Leyden dissertation, ch. 6; Padé, *Ann. Sci.
Éc. Norm. Sup.* 9, 1892; Baker & Graves-Morris, *Padé Approximants*, 1996).
With ``y = (s − s0)/s0``

    s^q = s0^q (1 + y)^q = s0^q Σ_{j≥0} C(q, j) y^j,

and the ``[n/n]`` approximant ``P_n(y)/Q_n(y)`` matches this series through
``y^{2n}`` (computed by :func:`scipy.interpolate.pade`).  Substituting back
``y = s/s0 − 1`` gives a biproper rational function ``R_n(s) = N(s)/D(s)`` of
degree ``n``.  First order about ``s0 = 1`` has the closed form

    R_1(s) = ((1 + q) s + (1 − q)) / ((1 − q) s + (1 + q)),

e.g. ``s^0.95 ≈ (1 + 39 s)/(39 + s)`` (Leyden ch. 6).

Properties (tested): ``R_n(s0) = s0^q`` and ``R_n`` agrees with ``s^q`` to order
``2n`` at ``s = s0``; because diagonal Padé approximants are invariant under
``s ↦ s0²/s`` and under reciprocation, ``R_n(s0²/s) = s0^{2q}/R_n(s)``, which on
the imaginary axis gives ``|R_n(j s0)| = s0^q`` exactly — the *magnitude* of
``(jω)^q`` is reproduced at ``ω = s0``, the phase ``qπ/2`` only approximately
(first order, ``q = 0.95``: 87.1° instead of 85.5°).  For ``0 < q < 1`` all poles
and zeros are real and negative.

Conventions: polynomial coefficients are highest power first (``numpy.polyval``,
``scipy.signal``), and the denominator is **monic** (leading coefficient 1).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.interpolate import pade
from scipy.signal import tf2ss

from fracmon_ros.core.errors import ConfigurationError, InputDataError, NumericalError

__all__ = [
    "pade_fractional_power",
    "pade_frequency_response",
    "pade_state_space",
]


def _check_args(q: float, order: int, s0: float) -> tuple[float, int, float]:
    """Validate ``(q, order, s0)`` and return them as ``(float, int, float)``."""
    try:
        qf = float(q)
    except (TypeError, ValueError):
        raise ConfigurationError(f"q must be a real number, got {q!r}") from None
    if not math.isfinite(qf):
        raise ConfigurationError(f"q must be finite, got {q!r}")
    if qf == round(qf):
        raise ConfigurationError(
            f"q = {q!r} is an integer: s^q is a polynomial and its [n/n] Padé "
            "approximant is degenerate; use s^q directly"
        )
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise ConfigurationError(f"order must be an integer, got {order!r}")
    if order < 1:
        raise ConfigurationError(
            f"order must be >= 1 (degree of numerator and denominator), got {order}")
    try:
        s0f = float(s0)
    except (TypeError, ValueError):
        raise ConfigurationError(f"s0 must be a real number, got {s0!r}") from None
    if not (math.isfinite(s0f) and s0f > 0.0):
        raise ConfigurationError(f"s0 must be a finite expansion point > 0, got {s0!r}")
    return qf, int(order), s0f


def pade_fractional_power(
    q: float, order: int = 1, s0: float = 1.0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``[order/order]`` Padé approximant of ``s^q`` about the real point ``s0 > 0``.

    ``s^q = s0^q Σ_j C(q, j) ((s − s0)/s0)^j`` is truncated after ``2·order + 1``
    terms, converted to the ``[n/n]`` Padé approximant in ``y = (s − s0)/s0``
    (:func:`scipy.interpolate.pade`) and mapped back to polynomials in ``s``.

    Parameters
    ----------
    q:
        Exponent; any finite non-integer real (``0 < q < 1`` for PD^q control).
    order:
        Degree ``n ≥ 1`` of numerator and denominator.
    s0:
        Expansion point, ``> 0`` (rad/s); the approximant is accurate near it.

    Returns
    -------
    (num, den):
        Coefficients highest power first, ``den`` monic (``den[0] == 1``).
        ``pade_fractional_power(0.95, 1, 1.0)`` is ``([39, 1], [1, 39])``.

    Raises
    ------
    ConfigurationError
        ``q`` not a finite non-integer real, ``order`` not an integer ``>= 1``, or ``s0`` not
        finite and positive.
    NumericalError
        The approximant is degenerate (a numerator or denominator of lower degree).
    """
    qf, n, s0f = _check_args(q, order, s0)
    # Taylor coefficients s0^q C(q, j), j = 0 … 2n, by C(q, j) = C(q, j−1)(q − j + 1)/j.
    coeffs = np.empty(2 * n + 1)
    coeffs[0] = 1.0
    for j in range(1, 2 * n + 1):
        coeffs[j] = coeffs[j - 1] * (qf - j + 1) / j
    coeffs *= s0f**qf
    p_y, q_y = pade(coeffs, n, n)
    y_of_s = np.poly1d([1.0 / s0f, -1.0])
    num = np.atleast_1d(p_y(y_of_s).coeffs).astype(np.float64)
    den = np.atleast_1d(q_y(y_of_s).coeffs).astype(np.float64)
    if num.size != n + 1 or den.size != n + 1 or den[0] == 0.0:
        raise NumericalError(
            f"Padé approximant of s^{qf} of order {n} about s0 = {s0f} is degenerate "
            f"(numerator degree {num.size - 1}, denominator degree {den.size - 1})"
        )
    lead = den[0]
    return num / lead, den / lead


def pade_state_space(
    q: float, order: int = 1, s0: float = 1.0
) -> tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
]:
    """State-space realisation ``(A, B, C, D)`` of the Padé approximant of ``s^q``.

    Parameters
    ----------
    q, order, s0
        As in :func:`pade_fractional_power`.

    Returns
    -------
    tuple of ndarray
        ``(A, B, C, D)`` of shapes ``(n, n)``, ``(n, 1)``, ``(1, n)``, ``(1, 1)``, controllable
        canonical form from :func:`scipy.signal.tf2ss`.

    Raises
    ------
    ConfigurationError
        As :func:`pade_fractional_power`.
    NumericalError
        A degenerate approximant.

    Notes
    -----
    ``ξ̇ = A ξ + B e``, ``y = C ξ + D e`` with ``Y(s)/E(s) = N(s)/D(s)`` from
    :func:`pade_fractional_power`: ``y ≈ D^q e`` for signals whose content lies near ``s0``.
    With ``ξ(0) = 0`` the output starts at ``D·e(0)``; the realisation is biproper (``D ≠ 0``).
    """
    num, den = pade_fractional_power(q, order, s0)
    a, b, c, d = tf2ss(num, den)
    return (
        np.asarray(a, dtype=np.float64),
        np.asarray(b, dtype=np.float64),
        np.asarray(c, dtype=np.float64),
        np.asarray(d, dtype=np.float64),
    )


def pade_frequency_response(
    q: float, order: int, s0: float, w: npt.ArrayLike
) -> npt.NDArray[np.complex128]:
    """Frequency response ``R_n(jω) = N(jω)/D(jω)`` of the Padé approximant of ``s^q``.

    Compare with the exact ``(jω)^q = ω^q e^{j q π/2}`` (``ω > 0``).

    Parameters
    ----------
    q, order, s0:
        As in :func:`pade_fractional_power`.
    w:
        Angular frequencies ω (rad/s), finite reals; any shape.

    Returns
    -------
    ndarray of complex
        ``R_n(jω)`` with the shape of ``w``.

    Raises
    ------
    InputDataError
        Non-finite frequencies.
    ConfigurationError, NumericalError
        As :func:`pade_fractional_power`.
    """
    w_arr = np.asarray(w, dtype=np.float64)
    if not np.all(np.isfinite(w_arr)):
        raise InputDataError("w contains non-finite frequencies (nan or inf)")
    num, den = pade_fractional_power(q, order, s0)
    s = 1j * w_arr
    return np.polyval(num, s) / np.polyval(den, s)
