"""Fractional-order identification from frequency-response data (Leyden 2018, ch. 4).

The model is a sum of fractional powers on a grid of orders ``α_k`` (default 0, 1/6, … 13/6):

    F(s) = (1 + b₁) / (1 + a₁ + Σ_{k≥2} a_k s^{α_k}),                                      (4.1)

fitted to measured ``G(jω_i)`` by minimising the relative absolute error

    J = Σ_i |F(jω_i) − G(jω_i)| / |G(jω_i)|                                                  (4.2)

with SQP under the bounds ``a_k ≥ 0``, ``a₁, b₁ ≥ −1``.  Numerator and denominator of (4.1) can be
scaled together without changing ``F``, so we fix the numerator's constant term to 1 (``1 + b₁ > 0``
for any useful fit) and fit the non-negative denominator coefficients ``d_k`` — the same set of
models, without the flat direction.  Optional further numerator orders ``β_j`` add ``n_j s^{β_j}``
(``n_j ≥ 0``).

Conditioning (docs/science.md): the columns ``(jω)^α`` span many decades when the band is far from
1 rad/s, and plain SQP then lands in different local minima on float rounding alone.  We therefore
fit in the normalised frequency ``ŝ = s/ω₀`` (ω₀ = geometric centre of the band; coefficients map
back as ``d_k = d̂_k ω₀^(−α_k)``), start from single-order models matched in gain at ω₀ (the
half-order one first, as the dissertation does) and keep the lowest ``J``.  The gradient of (4.2)
is analytic: with ``r_i = (F_i − G_i)/|G_i|``, ``∂J/∂θ = Σ_i Re( conj(r_i)/|r_i| ∂F_i/∂θ )/|G_i|``.

Reported coefficients are scaled so the highest order present in the denominator has coefficient
1 (the dissertation's convention); shares are the denominator coefficients over their sum, in the
original frequency units; the dominant order has the largest share, and orders whose share is
within ``tie_ratio`` of it are reported with it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from scipy.optimize import approx_fprime, minimize

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.identification.formatting import format_transfer_function

__all__ = ["FitResult", "order_grid", "parse_order", "fit_fractional_model", "cost_j",
           "check_frequency_response"]

_BAD_COST = 1e6

ACTIVE_THRESHOLD = 1e-6
"""A term smaller than this fraction of its polynomial at every frequency is treated as absent."""


def parse_order(value: str | float | Fraction) -> Fraction:
    """An order or resolution as an exact fraction: ``"1/6"``, ``"0.01"``, ``13/6`` …"""
    if isinstance(value, Fraction):
        return value
    try:
        frac = Fraction(str(value).strip())
    except (ValueError, ZeroDivisionError):
        raise ConfigurationError(
            f"order {value!r} is not a number or a fraction like 1/6") from None
    return frac.limit_denominator(10**6) if isinstance(value, float) else frac


def order_grid(resolution: str | float | Fraction = Fraction(1, 6),
               max_order: str | float | Fraction = Fraction(13, 6)) -> np.ndarray:
    """Orders 0, r, 2r, … max_order; each is the float nearest ``k·r`` computed exactly.

    Building the grid from exact fractions makes the fit independent of how the grid was
    written (``k/6`` and ``arange`` round differently).
    """
    res = parse_order(resolution)
    top = parse_order(max_order)
    if res <= 0:
        raise ConfigurationError(f"resolution {resolution} must be positive")
    if top <= 0:
        raise ConfigurationError(f"max order {max_order} must be positive")
    steps = top / res
    if steps.denominator != 1:
        raise ConfigurationError(f"resolution {resolution} does not divide the range 0…{max_order} "
                                 f"({float(steps):g} steps); pick a resolution r with max/r whole")
    return np.array([float(i * res) for i in range(int(steps) + 1)])


@dataclass
class FitResult:
    """An identified fractional model ``numerator / Σ_k coefficients[k] s^orders[k]``."""

    orders: np.ndarray
    coefficients: np.ndarray
    numerator: float
    numerator_orders: np.ndarray
    numerator_coefficients: np.ndarray
    J: float
    shares: np.ndarray
    dominant_order: float
    dominant_orders: list[float]
    frequencies: np.ndarray
    response: np.ndarray
    omega0: float
    iterations: int = 0
    starts: int = 0
    extra: dict = field(default_factory=dict)

    def evaluate(self, w: np.ndarray) -> np.ndarray:
        """The fitted model at ``s = jω``."""
        s = 1j * np.asarray(w, dtype=float)
        den = np.power.outer(s, self.orders) @ self.coefficients
        num = np.power.outer(s, self.numerator_orders) @ self.numerator_coefficients
        return num / den

    @property
    def mean_order(self) -> float:
        """Share-weighted mean order ``Σ shares_k α_k``."""
        return float(self.shares @ self.orders)

    def as_dict(self) -> dict:
        """JSON-ready summary (present terms only in ``orders``/``coefficients``)."""
        present = self.coefficients > 0
        return {
            "orders": self.orders[present].tolist(),
            "coefficients": self.coefficients[present].tolist(),
            "shares": self.shares[present].tolist(),
            "numerator": self.numerator,
            "numerator_orders": self.numerator_orders.tolist(),
            "numerator_coefficients": self.numerator_coefficients.tolist(),
            "J": self.J,
            "dominant_order": self.dominant_order,
            "dominant_orders": self.dominant_orders,
            "mean_order": self.mean_order,
            "frequencies": self.frequencies.tolist(),
            "grid": self.orders.tolist(),
            "omega0": self.omega0,
            "transfer_function": format_transfer_function(self),
        }


def check_frequency_response(w: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate frequency-response data and return it sorted by frequency.

    1-D arrays of the same length, at least two points, ω finite and > 0 (rad/s), G finite and
    non-zero; an InputDataError says which condition failed.
    """
    w = np.asarray(w, dtype=float)
    g = np.asarray(g, dtype=complex)
    if w.ndim != 1 or w.shape != g.shape:
        raise InputDataError(f"frequencies ({w.shape}) and response ({g.shape}) must be 1-D and "
                             "the same length")
    if w.size < 2:
        raise InputDataError("need at least two frequencies")
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise InputDataError("frequencies must be finite and positive (rad/s)")
    if np.any(~np.isfinite(g)) or np.any(g == 0):
        raise InputDataError("response must be finite and non-zero at every frequency")
    order = np.argsort(w)
    return w[order], g[order]


def cost_j(model: np.ndarray, data: np.ndarray) -> float:
    """Eq. (4.2): ``Σ |F − G| / |G|``."""
    return float(np.sum(np.abs(model - data) / np.abs(data)))


class _Problem:
    """J(θ) and its gradient in normalised frequency; θ = [d̂ (den), n̂ (numerator extras)]."""

    def __init__(self, w_hat: np.ndarray, g: np.ndarray, orders: np.ndarray,
                 num_orders: np.ndarray) -> None:
        s = 1j * w_hat
        self.g = g
        self.inv_abs_g = 1.0 / np.abs(g)
        self.nd = orders.size
        # Real and imaginary parts stacked: one real matrix-vector product per evaluation
        # (complex-by-real products go through a slow, thread-contended zgemv path).
        self.den_stack = _stack(np.power.outer(s, orders))            # (2 nf, nd)
        self.num_stack = _stack(np.power.outer(s, num_orders[1:]))    # constant fixed at 1

    def restricted(self, den_idx: np.ndarray) -> _Problem:
        """The same problem on the denominator columns ``den_idx`` (numerator terms kept)."""
        sub = object.__new__(_Problem)
        sub.g, sub.inv_abs_g = self.g, self.inv_abs_g
        sub.nd = den_idx.size
        sub.den_stack = self.den_stack[:, den_idx]
        sub.num_stack = self.num_stack
        return sub

    def _complex(self, stacked: np.ndarray) -> np.ndarray:
        half = stacked.size // 2
        return stacked[:half] + 1j * stacked[half:]

    def model(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        den = self._complex(self.den_stack @ theta[: self.nd])
        den = np.where(den == 0, 1e-300, den)  # all-zero trial points of the line search
        num = 1.0 + self._complex(self.num_stack @ theta[self.nd:])
        return num / den, num, den

    def __call__(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            f, num, den = self.model(theta)
            r = (f - self.g) * self.inv_abs_g
            mag = np.abs(r)
            j = float(mag.sum())
            unit = np.where(mag > 0, np.conj(r) / np.where(mag > 0, mag, 1.0), 0.0)
            unit = unit * self.inv_abs_g
            # ∂F/∂d_k = −F/den · s^α_k ; ∂F/∂n_j = s^β_j / den
            grad_den = _real_product(unit * (-f / den), self.den_stack)
            grad_num = _real_product(unit / den, self.num_stack)
        grad = np.concatenate([grad_den, grad_num])
        if not np.isfinite(j) or not np.all(np.isfinite(grad)):
            # a line-search trial at (numerically) zero denominator: steer back, never NaN
            return _BAD_COST, np.nan_to_num(grad, nan=0.0, posinf=0.0, neginf=0.0)
        return j, grad


def _stack(columns: np.ndarray) -> np.ndarray:
    """``[Re C; Im C]`` as one real array."""
    return np.ascontiguousarray(np.vstack([columns.real, columns.imag]))


def _real_product(v: np.ndarray, stacked: np.ndarray) -> np.ndarray:
    """``Re(v @ C)`` from the stacked ``[Re C; Im C]``: ``Re v @ Re C − Im v @ Im C``."""
    return np.concatenate([v.real, -v.imag]) @ stacked


def _gain_at_centre(w_hat: np.ndarray, g: np.ndarray) -> float:
    """|G| at ω̂ = 1, interpolated in log-log between the nearest measured points."""
    return float(np.exp(np.interp(0.0, np.log(w_hat), np.log(np.abs(g)))))


def _starts(orders: np.ndarray, num_orders: np.ndarray, dissertation_coef: float) -> list:
    """Single-order starting models for gain-normalised data (|G| = 1 at ω̂ = 1): the ½-order
    model matched in gain, the dissertation's ``1/s^½`` (coefficient ``dissertation_coef`` in
    these units), then every order on a 1/6 sub-grid, matched in gain."""
    nn = num_orders.size - 1
    starts: list[np.ndarray] = []

    def single(alpha: float, coef: float) -> None:
        idx = int(np.argmin(np.abs(orders - alpha)))
        theta = np.zeros(orders.size + nn)
        theta[idx] = coef
        if not any(np.array_equal(theta, t) for t in starts):
            starts.append(theta)

    single(0.5, 1.0)
    single(0.5, dissertation_coef)  # b1 = 0, a1 = −1, a_½ = 1 in the raw units
    for alpha in np.arange(0, orders.max() + 1e-9, 1 / 6):
        single(float(alpha), 1.0)
    return starts


def fit_fractional_model(w: np.ndarray, g: np.ndarray,
                         resolution: str | float | Fraction = Fraction(1, 6),
                         max_order: str | float | Fraction = Fraction(13, 6),
                         numerator_orders: tuple[float, ...] = (0.0,),
                         tie_ratio: float = 0.8, max_iter: int = 2000,
                         gradient: str = "analytic", normalise: bool = True,
                         orders: np.ndarray | None = None,
                         working_set_above: int = 40) -> FitResult:
    """Fit model (4.1) to ``G(jω)`` samples by SQP on eq. (4.2); see the module docstring.

    Grids with more than ``working_set_above`` coefficients (e.g. resolution 0.01) are solved by
    SQP on a working set of orders grown until the KKT conditions of the full grid hold (every
    absent order has ``∂J/∂d_k ≥ 0``): the same optimality conditions as SQP on all orders at
    once, at a cost set by the few orders present rather than by the grid.
    ``gradient="numeric"`` uses SLSQP's finite differences (the dissertation's set-up, kept as the
    benchmark baseline); ``normalise=False`` fits in raw rad/s from the dissertation's start only.
    """
    w, g = check_frequency_response(w, g)
    if gradient not in ("analytic", "numeric"):
        raise ConfigurationError(f"gradient {gradient!r} is not 'analytic' or 'numeric'")
    grid = order_grid(resolution, max_order) if orders is None else np.asarray(orders, float)
    num_orders = np.asarray(numerator_orders, dtype=float)
    if (num_orders.size == 0 or num_orders[0] != 0.0 or not np.all(np.diff(num_orders) > 0)
            or not np.isfinite(num_orders[-1])):
        raise ConfigurationError("numerator_orders must be finite, start at 0 and increase")

    omega0 = float(np.exp(np.mean(np.log(w)))) if normalise else 1.0
    w_hat = w / omega0
    # J is invariant to a common gain, the optimiser is not: fit G/|G(ω₀)| and scale back.
    gain = _gain_at_centre(w_hat, g) if normalise else 1.0
    g_unit = g / gain
    problem = _Problem(w_hat, g_unit, grid, num_orders)
    dissertation_coef = gain * omega0**0.5
    if not normalise:
        starts = _starts(grid, num_orders, dissertation_coef)[1:2]
    elif grid.size + num_orders.size <= working_set_above:
        starts = _starts(grid, num_orders, dissertation_coef)
    else:
        starts = _coarse_starts(w_hat, g_unit, grid, num_orders, dissertation_coef, max_iter)

    if gradient == "analytic":
        fun, jac = problem, True
    else:
        fun, jac = (lambda th: problem(th)[0]), None
    solve = _full_sqp if grid.size + num_orders.size <= working_set_above else _working_set_sqp

    best_theta, best_j, total_iter = None, np.inf, 0
    for theta0 in starts:
        theta, nit = solve(fun, jac, problem, theta0, max_iter)
        total_iter += nit
        j, _ = problem(theta)
        if j < best_j:
            best_theta, best_j = theta, j
    assert best_theta is not None
    return _result(best_theta, grid, num_orders, omega0, gain, w, g, tie_ratio,
                   total_iter, len(starts))


def _coarse_starts(w_hat: np.ndarray, g: np.ndarray, grid: np.ndarray, num_orders: np.ndarray,
                   dissertation_coef: float, max_iter: int,
                   keep: int = 5) -> list[np.ndarray]:
    """Starts for a fine grid: the best few local minima on the 1/6 grid, each coefficient moved
    to the nearest fine-grid order (normalised units, so ``ŝ^α`` barely changes near ω̂ = 1)."""
    coarse = np.array([a for a in np.arange(0, grid.max() + 1e-9, 1 / 6)])
    problem = _Problem(w_hat, g, coarse, num_orders)
    minima = []
    for theta0 in _starts(coarse, num_orders, dissertation_coef):
        theta, _ = _full_sqp(problem, True, problem, theta0, max_iter)
        minima.append((problem(theta)[0], theta))
    minima.sort(key=lambda t: t[0])
    starts = []
    for _, theta in minima[:keep]:
        fine = np.zeros(grid.size + num_orders.size - 1)
        for alpha, c in zip(coarse, theta[: coarse.size], strict=True):
            fine[int(np.argmin(np.abs(grid - alpha)))] += c
        fine[grid.size:] = theta[coarse.size:]
        starts.append(fine)
    return starts


def _full_sqp(fun, jac, problem: _Problem, theta0: np.ndarray,
              max_iter: int) -> tuple[np.ndarray, int]:
    """SLSQP on every coefficient at once, bounds ``θ ≥ 0``."""
    res = minimize(fun, theta0, jac=jac, method="SLSQP", bounds=[(0.0, None)] * theta0.size,
                   options={"maxiter": max_iter, "ftol": 1e-13})
    return np.clip(res.x, 0.0, None), int(res.nit)


def _working_set_sqp(fun, jac, problem: _Problem, theta0: np.ndarray, max_iter: int,
                     add_per_round: int = 8, max_rounds: int = 40) -> tuple[np.ndarray, int]:
    """SLSQP restricted to a working set ``W``; grow ``W`` by the absent coefficients with the
    most negative gradient until none is negative (KKT of the bound-constrained full problem)."""
    theta = np.clip(theta0, 0.0, None)
    work = set(np.flatnonzero(theta > 0).tolist())
    total = 0
    for _ in range(max_rounds):
        den_idx = np.array(sorted(i for i in work if i < problem.nd), dtype=int)
        sub = problem.restricted(den_idx)
        idx = np.concatenate([den_idx, np.arange(problem.nd, theta.size)])
        if jac is True:
            sub_fun, sub_jac = sub, True
        else:
            def sub_fun(x: np.ndarray, sub: _Problem = sub) -> float:
                return sub(x)[0]
            sub_jac = None
        res = minimize(sub_fun, theta[idx], jac=sub_jac, method="SLSQP",
                       bounds=[(0.0, None)] * idx.size,
                       options={"maxiter": max_iter, "ftol": 1e-13})
        total += int(res.nit)
        theta = np.zeros_like(theta)
        theta[idx] = np.clip(res.x, 0.0, None)
        if jac is True:
            j, grad = problem(theta)
        else:  # the finite-difference baseline checks optimality with finite differences too
            j = fun(theta)
            grad = approx_fprime(theta, fun, 1.49e-8)
        absent = np.flatnonzero(theta == 0)
        tol = 1e-7 * max(1.0, j)
        violating = absent[grad[absent] < -tol]
        work = {int(i) for i in np.flatnonzero(theta > 0)}
        if violating.size == 0:
            break
        order = violating[np.argsort(grad[violating])][:add_per_round]
        work |= {int(i) for i in order}
    return theta, total


def _negligible(coef: np.ndarray, orders: np.ndarray, w_hat: np.ndarray) -> np.ndarray:
    """Terms ``c_k ŝ^α_k`` whose size stays below ACTIVE_THRESHOLD · Σ_k |c_k ŝ^α_k| on the band."""
    terms = np.abs(coef)[None, :] * w_hat[:, None] ** orders[None, :]
    total = terms.sum(axis=1, keepdims=True)
    return np.all(terms < ACTIVE_THRESHOLD * total, axis=0)


def _result(theta: np.ndarray, grid: np.ndarray, num_orders: np.ndarray, omega0: float,
            gain: float, w: np.ndarray, g: np.ndarray, tie_ratio: float, iterations: int,
            starts: int) -> FitResult:
    nd = grid.size
    d_hat = theta[:nd].copy()
    n_hat = np.concatenate([[1.0], theta[nd:]])
    # A term is absent when it never reaches ACTIVE_THRESHOLD of its polynomial anywhere in the
    # band: SQP leaves such crumbs (1e-12 s^(4/3) …) and scaling by one would blow the rest up.
    w_hat = w / omega0
    d_hat[_negligible(d_hat, grid, w_hat)] = 0.0
    n_hat[_negligible(n_hat, num_orders, w_hat)] = 0.0
    # back to rad/s: s^α = ω₀^α ŝ^α, so d_k = d̂_k ω₀^(−α_k)
    den = d_hat * omega0 ** (-grid)
    num = gain * n_hat * omega0 ** (-num_orders)
    scale = den[np.flatnonzero(den > 0)[-1]]
    den, num = den / scale, num / scale
    shares = den / den.sum()
    top = float(shares.max())
    dominant_idx = [i for i in np.argsort(-shares) if shares[i] >= tie_ratio * top]
    fit = FitResult(orders=grid, coefficients=den, numerator=float(num[0]),
                    numerator_orders=num_orders, numerator_coefficients=num, J=0.0,
                    shares=shares, dominant_order=float(grid[dominant_idx[0]]),
                    dominant_orders=[float(grid[i]) for i in dominant_idx],
                    frequencies=w, response=g, omega0=omega0, iterations=iterations,
                    starts=starts)
    fit.J = cost_j(fit.evaluate(w), g)
    return fit
