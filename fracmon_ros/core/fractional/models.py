"""Time-domain solution of the chapter-3 fractional-order network models.

Leyden (dissertation 2018, ch. 3, eq. 3.5) reduces a large massless binary tree
of springs ``k`` and dampers ``b`` carrying a mass ``m`` at its last layer to the
half-order model

    m ẍ_last + √(k b) D^½ x_last = √(k b) D^½ x_11,

driven by the root motion ``x_11``; damaged trees use order 2/3 or 1/3 and a
magnitude factor ``M`` in place of ``√(k b)``.  All of these are instances of the
*motion-driven* model

    mass · ẍ + gain · D^q x = gain · D^q u                      (1)

and, more generally, of the *force-driven* model

    mass · ẍ + gain · D^q x = f                                 (2)

both with zero initial conditions (``x = ẋ = 0`` and zero history before the
first sample).

Discretisation (semi-implicit GL stepping).  With ``t_n = n·dt`` the inertia term
is the backward second difference ``ẍ_n ≈ (x_n − 2x_{n−1} + x_{n−2})/dt²`` and
``D^q`` the Grünwald–Letnikov sum ``dt^(−q) Σ_{j=0..n} w_j x_{n−j}``,
``w_j = (−1)^j C(q, j)`` (see :mod:`fracmon_ros.core.fractional.grunwald`).  Every term is
evaluated at ``t_n``, so each step solves one scalar equation for ``x_n``:

    a_0 x_n = r_n − Σ_{j=1..n} a_j x_{n−j},                      (3)

    a_j = (mass/dt²)·[1, −2, 1, 0, …]_j + gain·dt^(−q)·w_j,

with ``r_n = f_n`` for (2) and ``r_n = gain·dt^(−q) Σ_j w_j u_{n−j}`` for (1).
The scheme is first order, ``O(dt)``, for inputs that start smoothly from zero.

Fast evaluation.  The coefficients ``a_j`` do not depend on ``n``: (3) is the
forward substitution of a lower-triangular *Toeplitz* system ``T x = r``
(``T_{nm} = a_{n−m}``) whose symbol is the power series ``a(z) = Σ a_j z^j
= (mass/dt²)(1 − z)² + gain·dt^(−q)(1 − z)^q``.  ``method="fft"`` solves it by
divide and conquer (the FFT history splitting of Hairer, Lubich & Schlichte,
*Fast numerical solution of nonlinear Volterra convolution equations*, SIAM J.
Sci. Stat. Comput. 6, 1985, applied to the linear GL recursion): solve the
first half, add its whole history contribution to the second half with one FFT
convolution, recurse; blocks of :data:`BLOCK` samples are solved densely, and
the few leading coefficients (the large inertia terms) are applied exactly.
Cost ``O(N log² N)``; the arithmetic is the same sum (3) regrouped, so it agrees
with the sample-by-sample stepping ``method="direct"`` (``O(N²)``) to rounding.

Conditioning.  For ``mass > 0`` the operator is dominated by
``(mass/dt²)(1 − z)²``, a discrete double integration, so rounding errors of any
evaluation order grow with ``N``: against an extended-precision reference both
methods are off by 1e-12…2e-10 (relative to max |x|) at ``N = 3·10³``, by up
to a few 1e-9 at ``N = 2·10⁴`` (``dt = 10⁻³``), and by 1e-8…3e-8 at ``N = 10⁵``
(``dt = 10⁻⁴``, half-order tree model) — far below the ``O(dt)`` discretisation
error.  (Newton's iteration for the reciprocal series ``1/a(z)``,
the other textbook ``O(N log N)`` route, is numerically unstable for this symbol
because of its near-double zero at ``z = 1``, and is not used.)
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.linalg import solve_triangular, toeplitz
from scipy.signal import fftconvolve

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.fractional.grunwald import causal_convolve, gl_weights

__all__ = [
    "BLOCK",
    "ModelMethod",
    "RootAccelerationInput",
    "half_order_tree_model_gain",
    "model_symbol",
    "root_acceleration_test_input",
    "root_acceleration_test_velocity",
    "solve_fractional_force_model",
    "solve_fractional_model",
    "solve_lower_toeplitz",
]

ModelMethod = Literal["fft", "direct"]
_METHODS: tuple[str, ...] = ("fft", "direct")

BLOCK: int = 512
"""Leaf size of the divide-and-conquer Toeplitz solve (samples solved densely)."""

_HEAD: int = 16
"""Leading symbol coefficients applied exactly (not by FFT) across each split."""


class RootAccelerationInput(NamedTuple):
    """The root-acceleration test input of Leyden ch. 3 sampled at given times.

    Attributes
    ----------
    acceleration
        ``ẍ_11(t)``: 1 on [0, 1), −1 on [1, 2), 0 otherwise.
    displacement
        ``x_11(t)``: the double integral of the acceleration from rest at t = 0.
    """

    acceleration: npt.NDArray[np.float64]
    """ẍ_11(t): 1 on [0, 1), −1 on [1, 2), 0 otherwise."""
    displacement: npt.NDArray[np.float64]
    """x_11(t): the double integral of the acceleration from rest at t = 0."""


# --------------------------------------------------------------------------- checks


def _check_method(method: str) -> None:
    if method not in _METHODS:
        raise ConfigurationError(f"method must be one of {_METHODS}, got {method!r}")


def _check_positive(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigurationError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _check_nonnegative(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise ConfigurationError(f"{name} must be finite and >= 0, got {value!r}")
    return v


def _check_signal(x: npt.ArrayLike, name: str) -> npt.NDArray[np.float64]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 1:
        raise InputDataError(f"{name} must be a 1-D array of samples, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputDataError(f"{name} contains non-finite values (nan or inf)")
    return arr


# ------------------------------------------------------------- Toeplitz machinery


def _solve_blocked(
    a: npt.NDArray[np.float64], r: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Divide-and-conquer lower-triangular Toeplitz solve (``method="fft"``).

    The history of a solved half acting on the next half is split into the
    first :data:`_HEAD` coefficients, applied exactly with :func:`numpy.convolve`
    (they reach only the first few samples across the split), and the rest,
    applied with one FFT convolution.  The head holds the large, cancelling
    inertia coefficients ``(mass/dt²)·[1, −2, 1]``; keeping them out of the FFT
    keeps its norm-wise rounding error small.
    """
    n = r.size
    x = r.copy()
    b = min(BLOCK, n)
    t_block = toeplitz(a[:b], np.zeros(b))
    head = a[:_HEAD]
    tail = a.copy()
    tail[:_HEAD] = 0.0

    def solve(lo: int, hi: int) -> None:
        length = hi - lo
        if length <= b:
            x[lo:hi] = solve_triangular(
                t_block[:length, :length], x[lo:hi], lower=True, check_finite=False
            )
            return
        # split on a block boundary so that leaves are full blocks
        mid = lo + b * (-(-length // (2 * b)))
        solve(lo, mid)
        # history of x[lo:mid] acting on samples mid … hi-1: Σ_j a_{i−j} x_j
        x[mid:hi] -= fftconvolve(tail[:length], x[lo:mid])[mid - lo : length]
        j0 = max(lo, mid - _HEAD + 1)
        i1 = min(hi, mid + _HEAD - 1)
        x[mid:i1] -= np.convolve(head, x[j0:mid])[mid - j0 : i1 - j0]
        solve(mid, hi)

    solve(0, n)
    return x


def solve_lower_toeplitz(
    a: npt.ArrayLike,
    r: npt.ArrayLike,
    method: ModelMethod = "fft",
) -> npt.NDArray[np.float64]:
    """Solve ``T x = r`` for the lower-triangular Toeplitz ``T_{nm} = a_{n−m}``.

    Parameters
    ----------
    a
        The coefficients ``a_0, a_1, …`` (1-D, ``a_0 ≠ 0``); entries beyond ``len(a)`` are zero.
    r
        The right-hand side (1-D, finite).
    method
        ``"direct"``: forward substitution (``O(N²)``); ``"fft"``: the divide-and-conquer solve
        described in the module docstring (``O(N log² N)``).

    Returns
    -------
    ndarray
        ``x``, of the length of ``r``.

    Raises
    ------
    ConfigurationError
        An unknown ``method``.
    InputDataError
        ``r`` or ``a`` not 1-D or non-finite, ``a`` empty, or ``a_0 = 0`` (``T`` singular).

    Notes
    -----
    Equivalently ``Σ_{j=0..n} a_j x_{n−j} = r_n`` for every ``n``; forward substitution is
    ``x_n = (r_n − Σ_{j=1..n} a_j x_{n−j}) / a_0``.
    """
    _check_method(method)
    a_arr = np.asarray(a, dtype=np.float64)
    r_arr = _check_signal(r, "r")
    n = r_arr.size
    if a_arr.ndim != 1 or a_arr.size == 0:
        raise InputDataError(
            f"a must be a non-empty 1-D coefficient array, got shape {a_arr.shape}")
    if not np.all(np.isfinite(a_arr)):
        raise InputDataError("a contains non-finite values (nan or inf)")
    if a_arr[0] == 0.0:
        raise InputDataError("a[0] must be non-zero: the Toeplitz matrix T is singular otherwise")
    if n == 0:
        return np.empty(0, dtype=np.float64)
    if a_arr.size < n:
        a_arr = np.concatenate([a_arr, np.zeros(n - a_arr.size)])
    a_arr = a_arr[:n]
    if method == "fft":
        return _solve_blocked(a_arr, r_arr)
    # Forward substitution.  The solution is stored reversed (xr[n-1-i] = x_i) so
    # that the history x_{m-1}, …, x_0 is the contiguous slice xr[n-m:].
    inv_a0 = 1.0 / a_arr[0]
    tail = a_arr[1:]
    xr = np.zeros(n, dtype=np.float64)
    for m in range(n):
        acc = r_arr[m]
        if m:
            acc -= float(np.dot(tail[:m], xr[n - m :]))
        xr[n - 1 - m] = acc * inv_a0
    return xr[::-1].copy()


def model_symbol(n: int, dt: float, q: float, gain: float, mass: float) -> npt.NDArray[np.float64]:
    """First ``n`` coefficients ``a_j`` of the discretised operator ``mass·D² + gain·D^q``.

    Parameters
    ----------
    n
        Number of coefficients.
    dt
        Sample interval, ``> 0``.
    q, gain, mass
        Order, coefficient of ``D^q`` and coefficient of ``D²``, all ``>= 0``.

    Returns
    -------
    ndarray
        ``a_0 … a_{n−1}``.

    Raises
    ------
    ConfigurationError
        ``dt`` not positive, or ``q``, ``gain`` or ``mass`` negative or non-finite.

    Notes
    -----
    ``a(z) = (mass/dt²)(1 − z)² + gain·dt^(−q)(1 − z)^q`` — backward second difference plus
    Grünwald–Letnikov weights (eq. (3) of the module docstring).
    """
    dt = _check_positive(dt, "dt")
    q = _check_nonnegative(q, "q")
    gain = _check_nonnegative(gain, "gain")
    mass = _check_nonnegative(mass, "mass")
    a = gain * dt ** (-q) * gl_weights(q, n)
    if mass != 0.0:
        c = mass / dt**2
        for j, coef in enumerate((1.0, -2.0, 1.0)[: max(n, 0)]):
            a[j] += c * coef
    return a


# ------------------------------------------------------------------ model solvers


def solve_fractional_force_model(
    f: npt.ArrayLike,
    dt: float,
    q: float,
    gain: float,
    mass: float,
    method: ModelMethod = "fft",
) -> npt.NDArray[np.float64]:
    """Response ``x`` of ``mass·ẍ + gain·D^q x = f`` from rest (zero initial conditions).

    Parameters
    ----------
    f
        Force samples ``f_0 … f_{N−1}`` at ``t_n = n·dt`` (1-D).
    dt
        Sample interval, ``> 0``.
    q
        Order of the fractional term, ``>= 0``.
    gain
        Coefficient of ``D^q x``, ``>= 0``.
    mass
        Coefficient of ``ẍ``, ``>= 0``; ``mass`` and ``gain`` cannot both be 0.
    method
        ``"fft"`` (``O(N log² N)``, default) or ``"direct"`` (``O(N²)`` stepping).

    Returns
    -------
    ndarray
        ``x_0 … x_{N−1}``.

    Raises
    ------
    ConfigurationError
        An unknown ``method``, a parameter out of range, or ``mass = gain = 0``.
    InputDataError
        ``f`` not 1-D or non-finite.

    Notes
    -----
    Semi-implicit Grünwald–Letnikov stepping (Leyden dissertation eq. 3.5): at every
    ``t_n = n·dt``

        (mass/dt²)(x_n − 2x_{n−1} + x_{n−2}) + gain·dt^(−q) Σ_{j=0..n} w_j x_{n−j} = f_n,

    ``w_j = (−1)^j C(q, j)``, solved for ``x_n``.  With ``mass = 0`` this is the GL fractional
    integral ``x = D^(−q) f / gain``; with ``q = 1`` it is implicit Euler for
    ``mass·ẍ + gain·ẋ = f``.  First order, ``O(dt)``.
    """
    _check_method(method)
    f_arr = _check_signal(f, "f")
    dt = _check_positive(dt, "dt")
    q = _check_nonnegative(q, "q")
    gain = _check_nonnegative(gain, "gain")
    mass = _check_nonnegative(mass, "mass")
    if gain == 0.0 and mass == 0.0:
        raise ConfigurationError("mass and gain are both 0: the model 0 = f has no solution x")
    a = model_symbol(f_arr.size, dt, q, gain, mass)
    return solve_lower_toeplitz(a, f_arr, method=method)


def solve_fractional_model(
    u: npt.ArrayLike,
    dt: float,
    q: float,
    gain: float,
    mass: float,
    method: ModelMethod = "fft",
) -> npt.NDArray[np.float64]:
    """Response ``x`` of ``mass·ẍ + gain·D^q x = gain·D^q u`` from rest.

    Parameters
    ----------
    u
        Input motion samples ``u_0 … u_{N−1}`` at ``t_n = n·dt`` (1-D).
    dt
        Sample interval, ``> 0``.
    q
        Order, ``>= 0``.
    gain
        Coefficient ``√(k b)`` or ``M``, ``> 0``.
    mass
        Last-layer mass, ``>= 0``.
    method
        ``"fft"`` (``O(N log² N)``, default) or ``"direct"`` (``O(N²)`` stepping).

    Returns
    -------
    ndarray
        ``x_0 … x_{N−1}``; ``mass = 0`` gives ``x = u`` exactly (a copy).

    Raises
    ------
    ConfigurationError
        An unknown ``method`` or a parameter out of range.
    InputDataError
        ``u`` not 1-D or non-finite.

    Notes
    -----
    This is Leyden's chapter-3 tree model (dissertation eq. 3.5): ``u = x_11`` is the root
    motion, ``x`` the last-layer mass's motion, ``gain = √(k b)`` for the healthy half-order
    tree (``q = 1/2``) or the magnitude factor ``M`` for the damaged orders 2/3, 1/3.  The
    right-hand side is the GL derivative ``r_n = gain·dt^(−q) Σ_j w_j u_{n−j}`` and the response
    then follows from :func:`solve_fractional_force_model` with ``f = r``.
    """
    _check_method(method)
    u_arr = _check_signal(u, "u")
    dt = _check_positive(dt, "dt")
    q = _check_nonnegative(q, "q")
    gain = _check_positive(gain, "gain")
    mass = _check_nonnegative(mass, "mass")
    if mass == 0.0:
        return u_arr.copy()
    n = u_arr.size
    r = gain * dt ** (-q) * causal_convolve(gl_weights(q, n), u_arr, method=method)
    a = model_symbol(n, dt, q, gain, mass)
    return solve_lower_toeplitz(a, r, method=method)


# ------------------------------------------------------------ chapter-3 helpers


def half_order_tree_model_gain(k: float, b: float) -> float:
    """Gain ``√(k b)`` of the infinite massless spring/damper tree, ``G_∞ = (k b s)^(−1/2)``.

    Parameters
    ----------
    k, b
        Spring and damping constants, ``> 0``.

    Returns
    -------
    float
        ``√(k b)``.

    Raises
    ------
    ConfigurationError
        ``k`` or ``b`` not finite and positive.

    Notes
    -----
    Leyden dissertation ch. 3: the tree's admittance is ``√(k b) s^½``, so the half-order model
    reads ``m ẍ + √(k b) D^½ x = √(k b) D^½ x_11``.
    """
    k = _check_positive(k, "k (spring constant)")
    b = _check_positive(b, "b (damping constant)")
    return math.sqrt(k * b)


def root_acceleration_test_input(t: npt.ArrayLike) -> RootAccelerationInput:
    """Root-acceleration test input of Leyden ch. 3 and its double integral.

    Parameters
    ----------
    t
        Sample times (s), finite; any shape.

    Returns
    -------
    RootAccelerationInput
        Acceleration and displacement at ``t``.

    Raises
    ------
    InputDataError
        Non-finite times.

    Notes
    -----
    Acceleration ``ẍ_11 = 1`` on ``[0, 1)``, ``−1`` on ``[1, 2)``, ``0`` otherwise.  Integrating
    twice from rest at ``t = 0``::

        x_11(t) = 0                         (t < 0)
                = t²/2                      (0 ≤ t < 1)
                = 1/2 + (t−1) − (t−1)²/2    (1 ≤ t < 2)
                = 1                         (t ≥ 2)

    i.e. a smooth-start unit displacement step completed at ``t = 2``.
    """
    t_arr = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(t_arr)):
        raise InputDataError("t contains non-finite values (nan or inf)")
    acc = np.where((t_arr >= 0.0) & (t_arr < 1.0), 1.0, 0.0) - np.where(
        (t_arr >= 1.0) & (t_arr < 2.0), 1.0, 0.0
    )
    s = t_arr - 1.0
    disp = np.select(
        [t_arr < 0.0, t_arr < 1.0, t_arr < 2.0],
        [np.zeros_like(t_arr), 0.5 * t_arr**2, 0.5 + s - 0.5 * s**2],
        default=1.0,
    )
    return RootAccelerationInput(acceleration=acc, displacement=disp)


def root_acceleration_test_velocity(t: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Velocity ``ẋ_11`` of the root-acceleration test input.

    Parameters
    ----------
    t
        Sample times (s), finite; any shape.

    Returns
    -------
    ndarray
        ``ẋ_11 = t`` on ``[0, 1)``, ``2 − t`` on ``[1, 2)``, ``0`` otherwise.

    Raises
    ------
    InputDataError
        Non-finite times.
    """
    t_arr = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(t_arr)):
        raise InputDataError("t contains non-finite values (nan or inf)")
    return np.select(
        [t_arr < 0.0, t_arr < 1.0, t_arr < 2.0],
        [np.zeros_like(t_arr), t_arr, 2.0 - t_arr],
        default=0.0,
    )
