"""Grünwald–Letnikov fractional derivatives of sampled signals.

The Grünwald–Letnikov (GL) derivative of order ``q`` of a signal sampled at
``t_n = n·dt`` (``f_n = f(t_n)``, lower terminal ``t = 0``, ``f = 0`` before it) is
approximated by the truncated GL sum

    D^q f(t_n) ≈ dt^(−q) · Σ_{j=0..n} w_j · f_{n−j},    w_j = (−1)^j · C(q, j),

(Podlubny, *Fractional Differential Equations*, 1999, eq. 2.54 and sec. 7.2;
Leyden, *System Monitoring by Tracking Fractional Order*, dissertation 2018,
eq. 3.5).  The weights are the Taylor coefficients of the symbol
``(1 − z)^q = Σ_j w_j z^j`` and follow from the recurrence

    w_0 = 1,    w_j = w_{j−1} · (1 − (q + 1)/j).

The approximation is first order, ``O(dt)``, for functions that are smooth on
``[0, t]`` and vanish at ``t = 0`` (Lubich, SIAM J. Math. Anal. 17, 1986).
``q`` may be any real number: ``q = 1`` gives the backward difference, ``q = 0``
the identity, and ``q < 0`` the GL fractional *integral* of order ``−q``.

Two evaluation methods give the same numbers: ``"fft"`` forms the whole
causal convolution at once with :func:`scipy.signal.fftconvolve`
(``O(N log N)``), and ``"direct"`` evaluates the sum term by term with
:func:`numpy.convolve` (``O(N²)``), kept as the reference.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.signal import fftconvolve

from fracmon_ros.core.errors import ConfigurationError, InputDataError

__all__ = ["GLMethod", "causal_convolve", "gl_derivative", "gl_weights"]

GLMethod = Literal["fft", "direct"]
_METHODS: tuple[str, ...] = ("fft", "direct")


def _check_order(q: float, name: str = "q") -> float:
    """Return ``q`` as a float, or raise ConfigurationError if it is not a finite real number."""
    try:
        qf = float(q)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a real number, got {q!r}") from None
    if not math.isfinite(qf):
        raise ConfigurationError(f"{name} must be finite, got {q!r}")
    return qf


def _check_method(method: str) -> str:
    """Raise ConfigurationError unless ``method`` is one of the supported evaluation methods."""
    if method not in _METHODS:
        raise ConfigurationError(f"method must be one of {_METHODS}, got {method!r}")
    return method


def gl_weights(q: float, n: int) -> npt.NDArray[np.float64]:
    """First ``n`` Grünwald–Letnikov weights ``w_0 … w_{n−1}`` of order ``q``.

    ``w_j = (−1)^j C(q, j)`` are the coefficients of ``(1 − z)^q = Σ_j w_j z^j``,
    computed by the recurrence ``w_0 = 1``, ``w_j = w_{j−1}(1 − (q + 1)/j)``
    (Podlubny 1999, eq. 7.6).  For a non-negative integer ``q`` the weights
    beyond ``j = q`` are exactly zero.

    Parameters
    ----------
    q:
        Order (any finite real; ``q < 0`` gives fractional-integral weights).
    n:
        Number of weights to return (``n ≥ 0``); a GL sum up to sample index
        ``N − 1`` needs ``n = N``.

    Returns
    -------
    ndarray of shape ``(n,)``

    Raises
    ------
    ConfigurationError
        ``q`` not a finite real, or ``n`` not an integer ``>= 0``.
    """
    qf = _check_order(q)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ConfigurationError(f"n must be an integer number of weights, got {n!r}")
    if n < 0:
        raise ConfigurationError(f"n must be >= 0 (number of weights), got {n}")
    w = np.empty(int(n), dtype=np.float64)
    if n == 0:
        return w
    # w_j / w_{j-1} = 1 - (q+1)/j ; a cumulative product evaluates the recurrence.
    w[0] = 1.0
    if n > 1:
        j = np.arange(1, n, dtype=np.float64)
        w[1:] = np.cumprod(1.0 - (qf + 1.0) / j)
    return w


def causal_convolve(
    h: npt.ArrayLike,
    f: npt.ArrayLike,
    method: GLMethod = "fft",
    axis: int = -1,
) -> npt.NDArray[np.float64]:
    """Causal (truncated) convolution of ``f`` with ``h``.

    Parameters
    ----------
    h
        Kernel, 1-D, with at least ``f.shape[axis]`` entries (extra entries are ignored).
    f
        Signal; may be N-D and is convolved along ``axis``.
    method
        ``"fft"``: :func:`scipy.signal.fftconvolve` (``O(N log N)``); ``"direct"``:
        :func:`numpy.convolve` term by term (``O(N²)``).
    axis
        Time axis of ``f``.

    Returns
    -------
    ndarray
        ``y`` with the shape of ``f``.

    Raises
    ------
    ConfigurationError
        An unknown ``method``.
    InputDataError
        ``h`` not 1-D, ``f`` a scalar, or ``h`` shorter than ``f`` along ``axis``.

    Notes
    -----
    ``y_n = Σ_{j=0..n} h_j f_{n−j}`` for ``n < len(f)``.
    """
    _check_method(method)
    h_arr = np.asarray(h, dtype=np.float64)
    f_arr = np.asarray(f, dtype=np.float64)
    if h_arr.ndim != 1:
        raise InputDataError(f"h must be 1-D, got shape {h_arr.shape}")
    if f_arr.ndim == 0:
        raise InputDataError("f must be at least 1-D (a sampled signal), got a scalar")
    f_arr = np.moveaxis(f_arr, axis, -1)
    n = f_arr.shape[-1]
    if h_arr.shape[0] < n:
        raise InputDataError(
            f"h has {h_arr.shape[0]} entries but f has {n} samples along axis {axis}"
        )
    h_arr = h_arr[:n]
    if n == 0:
        return np.moveaxis(np.zeros_like(f_arr), -1, axis)
    if method == "fft":
        hb = h_arr.reshape((1,) * (f_arr.ndim - 1) + (n,))
        y = fftconvolve(f_arr, hb, mode="full", axes=-1)[..., :n]
    else:
        flat = f_arr.reshape(-1, n)
        y = np.empty_like(flat)
        for row in range(flat.shape[0]):
            y[row] = np.convolve(h_arr, flat[row])[:n]
        y = y.reshape(f_arr.shape)
    return np.moveaxis(np.ascontiguousarray(y), -1, axis)


def gl_derivative(
    f: npt.ArrayLike,
    q: float,
    dt: float,
    method: GLMethod = "fft",
    axis: int = -1,
) -> npt.NDArray[np.float64]:
    """Grünwald–Letnikov derivative of order ``q`` at every sample of ``f``.

    Evaluates, for every ``n = 0 … N−1``,

        D^q f(t_n) ≈ dt^(−q) Σ_{j=0..n} w_j f_{n−j},   w_j = (−1)^j C(q, j)

    (Grünwald–Letnikov; Leyden dissertation eq. 3.5), with the lower terminal
    at the first sample and ``f = 0`` before it.  Accuracy is ``O(dt)`` for
    smooth ``f`` with ``f(0) = 0``.

    Parameters
    ----------
    f:
        Samples ``f_0 … f_{N−1}`` (N-D allowed; the time axis is ``axis``).
    q:
        Order; any finite real (``q < 0`` is the GL integral of order ``−q``).
    dt:
        Sample interval, ``> 0``.
    method:
        ``"fft"`` (``O(N log N)``, default) or ``"direct"`` (``O(N²)``
        reference); they agree to rounding (about 1e-13 relative to the
        largest output magnitude).
    axis:
        Time axis of ``f``.

    Returns
    -------
    ndarray with the shape of ``f``

    Raises
    ------
    ConfigurationError
        ``q`` not a finite real, an unknown ``method``, or ``dt`` not finite and positive.
    InputDataError
        ``f`` a scalar or non-finite, or ``axis`` out of range.
    """
    qf = _check_order(q)
    _check_method(method)
    dtf = float(dt)
    if not (math.isfinite(dtf) and dtf > 0.0):
        raise ConfigurationError(f"dt must be a finite positive sample interval, got {dt!r}")
    f_arr = np.asarray(f, dtype=np.float64)
    if f_arr.ndim == 0:
        raise InputDataError("f must be at least 1-D (a sampled signal), got a scalar")
    if not np.all(np.isfinite(f_arr)):
        raise InputDataError("f contains non-finite values (nan or inf)")
    try:
        n = f_arr.shape[axis]
    except IndexError:
        raise InputDataError(f"axis {axis} is out of range for f of shape {f_arr.shape}") from None
    w = gl_weights(qf, n)
    return causal_convolve(w, f_arr, method=method, axis=axis) * dtf ** (-qf)
