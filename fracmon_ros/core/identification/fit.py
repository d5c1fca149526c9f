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

Conditioning and starts (docs/science.md): the columns ``(jω)^α`` span many decades when the band
is far from 1 rad/s, and plain SQP then lands in different local minima on float rounding alone.
We therefore fit in the normalised frequency ``ŝ = s/ω₀`` (ω₀ = geometric centre of the band;
coefficients map back as ``d_k = d̂_k ω₀^(−α_k)``) and run SQP from several starts, keeping the
lowest ``J``:

1. the convex equation-error fit (:mod:`.equation_error`: NNLS on ``N − G·D``, re-weighted
   Sanathanan–Koerner / L1 style), which is exact on exact data whose orders are on the grid, on
   any band, whatever the last bits of the input;
2. on grids of up to ``working_set_above`` coefficients, the half-order model matched in gain
   at ω₀ and the dissertation's own start ``1/s^½``;
3. on finer grids, the finished fits on the NESTED_RESOLUTIONS grids they contain (0.1 and 1/6),
   which makes a finer grid never end with a higher J than those.

Each start and its SQP end point are candidates.  The gradient of (4.2) is analytic: with
``r_i = (F_i − G_i)/|G_i|``, ``∂J/∂θ = Σ_i Re( conj(r_i)/|r_i| ∂F_i/∂θ )/|G_i|``.

Readable coefficients: terms below ACTIVE_THRESHOLD of their polynomial everywhere on the band are
SQP crumbs and are zeroed; terms below PRUNE_SHARE (1 %) everywhere are dropped one at a time,
smallest first, re-fitting the others, while J stays within PRUNE_J_RTOL (1 %) of the best fit.
Reported coefficients are then scaled so the highest order present in the denominator has
coefficient 1 (the dissertation's convention); shares are the denominator coefficients over their
sum, in the original frequency units; the dominant order has the largest share, and orders whose
share is within ``tie_ratio`` of it are reported with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.identification.batch_refit import slsqp_one
from fracmon_ros.core.identification.equation_error import equation_error_fit
from fracmon_ros.core.identification.formatting import format_transfer_function

__all__ = ["FitResult", "FitProblem", "order_grid", "parse_order", "fit_fractional_model",
           "cost_j", "check_frequency_response", "refine", "value_range_problem"]

_BAD_COST = 1e6

ACTIVE_THRESHOLD = 1e-6
"""A term smaller than this fraction of its polynomial at every frequency is treated as absent."""


ORDER_DENOMINATOR = 1000
ORDER_TOLERANCE = 1e-6
"""An order written as a decimal within ORDER_TOLERANCE of a fraction with denominator at most
ORDER_DENOMINATOR is that fraction: ``0.1666666667`` is 1/6 (``0.16667`` is not, 3e-6 away)."""


def parse_order(value: str | float | Fraction) -> Fraction:
    """An order or resolution as an exact fraction: ``"1/6"``, ``"0.01"``, ``13/6``,
    ``"0.1666666667"`` (1/6: ORDER_TOLERANCE) …

    Parameters
    ----------
    value
        A fraction, a float, or text (a decimal or ``p/q``).

    Returns
    -------
    Fraction
        The fraction of denominator ≤ ORDER_DENOMINATOR within ORDER_TOLERANCE of the value,
        else the value's own exact fraction (a float's limited to denominators of 10⁶).

    Raises
    ------
    ConfigurationError
        Not a number or a fraction.
    """
    if isinstance(value, Fraction):
        return value
    try:
        frac = Fraction(str(value).strip())
    except (ValueError, ZeroDivisionError):
        raise ConfigurationError(
            f"order {value!r} is not a number or a fraction like 1/6") from None
    frac = frac.limit_denominator(10**6) if isinstance(value, float) else frac
    near = frac.limit_denominator(ORDER_DENOMINATOR)
    return near if abs(near - frac) <= ORDER_TOLERANCE else frac


def order_grid(resolution: str | float | Fraction = Fraction(1, 6),
               max_order: str | float | Fraction = Fraction(13, 6)) -> np.ndarray:
    """Orders 0, r, 2r, … max_order; each is the float nearest ``k·r`` computed exactly.

    Building the grid from exact fractions makes the fit independent of how the grid was
    written (``k/6`` and ``arange`` round differently).

    Parameters
    ----------
    resolution
        The step ``r`` (:func:`parse_order`), > 0.
    max_order
        The top order, > 0, a whole multiple of ``r``.

    Returns
    -------
    ndarray
        ``max_order/r + 1`` orders.

    Raises
    ------
    ConfigurationError
        A non-positive step or top, or a step that does not divide the range.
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
    """An identified fractional model ``numerator / Σ_k coefficients[k] s^orders[k]``.

    Attributes
    ----------
    orders
        The grid of denominator orders ``α_k``.
    coefficients
        The denominator's ``a_k`` (rad/s units), 0 for absent terms, scaled so the highest
        order present has coefficient 1.
    numerator
        The numerator's constant term in that scaling.
    numerator_orders, numerator_coefficients
        The numerator's orders ``β_j`` (0 first) and coefficients.
    J
        Eq. (4.2) of the fit.
    shares
        ``a_k / Σ a``.
    dominant_order, dominant_orders
        The order of the largest share, and every order whose share is within ``tie_ratio``
        of it (largest first).
    frequencies, response
        The data fitted, sorted by frequency.
    omega0
        The band's geometric centre ``ω₀`` (rad/s) of the normalised fit.
    iterations, starts
        SQP iterations and starts spent.
    extra
        Further results: ``J_unpruned``, ``J_weighted`` (weighted fits), ``structure``,
        ``down_weighted`` (:func:`~.frf_fit.identify_frf`) …
    """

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
        """The fitted model at ``s = jω``.

        Parameters
        ----------
        w
            Frequencies (rad/s).

        Returns
        -------
        ndarray of complex
            ``Σ_j b_j (jω)^{β_j} / Σ_k a_k (jω)^{α_k}``.
        """
        s = 1j * np.asarray(w, dtype=float)
        den = np.power.outer(s, self.orders) @ self.coefficients
        num = np.power.outer(s, self.numerator_orders) @ self.numerator_coefficients
        return num / den

    @property
    def mean_order(self) -> float:
        """Share-weighted mean order ``Σ shares_k α_k``."""
        return float(self.shares @ self.orders)

    def as_dict(self) -> dict:
        """JSON-ready summary (present terms only in ``orders``/``coefficients``).

        Returns
        -------
        dict
            The present terms and their shares, the numerator, J, the dominant and mean
            orders, the frequencies, the grid, ``omega0``, the model as text and (when known)
            ``J_unpruned``.
        """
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
        } | ({"J_unpruned": self.extra["J_unpruned"]} if "J_unpruned" in self.extra else {})


def check_frequency_response(w: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate frequency-response data and return it sorted by frequency.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.

    Returns
    -------
    tuple of ndarray
        ``(w, g)`` as float and complex arrays, sorted by frequency.

    Raises
    ------
    InputDataError
        Saying which condition failed: 1-D arrays of the same length, at least two points, ω
        finite and > 0, G finite and non-zero, values within the fit's range
        (:func:`value_range_problem`).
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
    problem = value_range_problem(w, g)
    if problem is not None:
        raise InputDataError(problem[1])
    order = np.argsort(w)
    return w[order], g[order]


VALUE_LIMIT = 1e150
"""Every ω and every |G| must lie in [1/VALUE_LIMIT, VALUE_LIMIT]: beyond it |G|² and the columns
``ŝ^α`` of the convex start overflow (``1e308 + 1e308j`` has no finite modulus) or lose their
precision (subnormal numbers such as 1e-320)."""

BAND_DECADES = 24
"""Widest band ω_max/ω_min in decades: ``ŝ^α`` with ŝ = ω/ω₀ spans α·decades, squared in NNLS."""

RESPONSE_DECADES = 100
"""Widest range |G|_max/|G|_min in decades (the equation-error columns G·ŝ^α are squared)."""


def value_range_problem(w: np.ndarray, g: np.ndarray) -> tuple[int, str] | None:
    """``(index, one-line reason)`` of the first point whose finite values the fit cannot use
    (VALUE_LIMIT, BAND_DECADES, RESPONSE_DECADES), or None.

    Parameters
    ----------
    w, g
        Finite frequencies (rad/s) and response.

    Returns
    -------
    tuple of (int, str) or None
        The point and the reason; None when every value can be fitted.

    Notes
    -----
    The scale of ``G`` is measured without overflow as ``max(|Re G|, |Im G|)``, within a factor
    √2 of |G|.
    """
    w = np.asarray(w, dtype=float)
    g = np.asarray(g, dtype=complex)
    size = np.maximum(np.abs(g.real), np.abs(g.imag))
    for name, values, unit in (("frequency", w, " rad/s"), ("response magnitude", size, "")):
        bad = np.flatnonzero((values > VALUE_LIMIT) | (values < 1.0 / VALUE_LIMIT))
        if bad.size:
            i = int(bad[0])
            return i, (f"point {i}: {name} {values[i]:g}{unit} is outside "
                       f"[{1 / VALUE_LIMIT:g}, {VALUE_LIMIT:g}]; rescale the data (other units)")
    for name, values, limit in (("frequencies", w, BAND_DECADES),
                                ("response magnitudes", size, RESPONSE_DECADES)):
        lo, hi = int(np.argmin(values)), int(np.argmax(values))
        decades = float(np.log10(values[hi]) - np.log10(values[lo]))
        if decades > limit:
            return hi, (f"point {hi}: {name} span {decades:.0f} decades ({values[lo]:g} … "
                        f"{values[hi]:g}, this one the largest); at most {limit} can be fitted")
    return None


def cost_j(model: np.ndarray, data: np.ndarray) -> float:
    """Eq. (4.2): ``Σ |F − G| / |G|``.

    Parameters
    ----------
    model
        ``F(jω_i)``.
    data
        ``G(jω_i)``.

    Returns
    -------
    float
        ``J`` (Leyden 2018, eq. 4.2).
    """
    return float(np.sum(np.abs(model - data) / np.abs(data)))


class FitProblem:
    """J(θ) and its gradient in normalised frequency; θ = [d̂ (den), n̂ (numerator extras)].

    Calling it gives ``(J, ∂J/∂θ)``; a trial point where J or its gradient is not finite gives a
    large cost and the finite part of the gradient.

    Parameters
    ----------
    w_hat
        Normalised frequencies ``ω/ω₀``.
    g
        The response fitted.
    orders
        The denominator's orders ``α_k``.
    num_orders
        The numerator's orders, 0 first (its constant is fixed at 1).
    weights
        Line weights ``u_i`` of ``J_u = Σ u_i |F_i − G_i| / |G_i|`` (None: 1).

    Notes
    -----
    With ``r_i = u_i (F_i − G_i)/|G_i|``, ``∂J/∂θ = Σ_i Re( conj(r_i)/|r_i| ∂F_i/∂θ ) u_i/|G_i|``,
    ``∂F/∂d_k = −F ŝ^{α_k}/D`` and ``∂F/∂n_j = ŝ^{β_j}/D`` (module docstring).
    """

    def __init__(self, w_hat: np.ndarray, g: np.ndarray, orders: np.ndarray,
                 num_orders: np.ndarray, weights: np.ndarray | None = None) -> None:
        s = 1j * w_hat
        self.g = g
        # line weights u_i (default 1): J_u = Σ u_i |F_i − G_i| / |G_i|, gradient alike
        self.line_weights = np.ones(g.size) if weights is None else np.asarray(weights, float)
        self.inv_abs_g = self.line_weights / np.abs(g)
        self.nd = orders.size
        # Real and imaginary parts stacked: one real matrix-vector product per evaluation
        # (complex-by-real products go through a slow, thread-contended zgemv path).
        self.den_stack = _stack(np.power.outer(s, orders))            # (2 nf, nd)
        self.num_stack = _stack(np.power.outer(s, num_orders[1:]))    # constant fixed at 1

    def with_data(self, g: np.ndarray) -> FitProblem:
        """The same frequencies and orders fitted to other data ``g`` (bootstrap replicates).

        Parameters
        ----------
        g
            The other response, on the same lines.

        Returns
        -------
        FitProblem
            Sharing the columns and the line weights.
        """
        other = object.__new__(FitProblem)
        other.__dict__.update(self.__dict__)
        other.g = np.asarray(g, dtype=complex)
        other.inv_abs_g = other.line_weights / np.abs(other.g)
        return other

    def restricted(self, den_idx: np.ndarray) -> FitProblem:
        """The same problem on the denominator columns ``den_idx`` (numerator terms kept).

        Parameters
        ----------
        den_idx
            Indices of the denominator orders kept.

        Returns
        -------
        FitProblem
            Whose θ is ``[d̂[den_idx], n̂]``.
        """
        sub = object.__new__(FitProblem)
        sub.g, sub.inv_abs_g, sub.line_weights = self.g, self.inv_abs_g, self.line_weights
        sub.nd = den_idx.size
        sub.den_stack = self.den_stack[:, den_idx]
        sub.num_stack = self.num_stack
        return sub

    @staticmethod
    def columns(stacked: np.ndarray) -> np.ndarray:
        """The complex columns ``ŝ^α`` back from ``[Re C; Im C]``.

        Parameters
        ----------
        stacked
            ``[Re C; Im C]`` (2 nf × n).

        Returns
        -------
        ndarray of complex
            ``C`` (nf × n).
        """
        half = stacked.shape[0] // 2
        return stacked[:half] + 1j * stacked[half:]

    def term_sizes(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``|θ_k ŝ_i^{α_k}|`` (nf × nd) and the numerator's, constant 1 first (nf × 1 + nn).

        Parameters
        ----------
        theta
            ``[d̂ (den), n̂ (numerator extras)]`` in normalised frequency.

        Returns
        -------
        tuple of ndarray
            The denominator's and the numerator's term sizes.
        """
        den = np.abs(self.columns(self.den_stack)) * theta[: self.nd]
        num = np.abs(self.columns(self.num_stack)) * theta[self.nd:]
        return den, np.hstack([np.ones((den.shape[0], 1)), num])

    def model(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The model ``F = N/D`` at the lines, with its numerator and denominator.

        Parameters
        ----------
        theta
            ``[d̂ (den), n̂ (numerator extras)]`` in normalised frequency.

        Returns
        -------
        tuple of ndarray
            ``(F, N, D)``; a zero ``D`` (an all-zero trial point) is replaced by 1e-300.
        """
        den = self.columns(self.den_stack @ theta[: self.nd])
        den = np.where(den == 0, 1e-300, den)  # all-zero trial points of the line search
        num = 1.0 + self.columns(self.num_stack @ theta[self.nd:])
        return num / den, num, den

    def __call__(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        # the optimisers' inner loop (~60 calls per SLSQP run): the numerator 1 (the default)
        # skips its empty products, and no operation is repeated; the arithmetic is model()'s
        plain_numerator = self.num_stack.shape[1] == 0
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if plain_numerator:
                den = self.columns(self.den_stack @ theta[: self.nd])
                den = np.where(den == 0, 1e-300, den)
                f = 1.0 / den
            else:
                f, _, den = self.model(theta)
            r = (f - self.g) * self.inv_abs_g
            mag = np.abs(r)
            j = float(mag.sum())
            nonzero = mag > 0
            unit = np.where(nonzero, np.conj(r) / np.where(nonzero, mag, 1.0), 0.0)
            unit = unit * self.inv_abs_g
            # ∂F/∂d_k = −F/den · s^α_k ; ∂F/∂n_j = s^β_j / den
            grad = _real_product(unit * (-f / den), self.den_stack)
            if not plain_numerator:
                grad = np.concatenate([grad, _real_product(unit / den, self.num_stack)])
        if not math.isfinite(j) or not np.isfinite(grad).all():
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


def _starts(orders: np.ndarray, nn: int, dissertation_coef: float) -> list[np.ndarray]:
    """The half-order starting models for gain-normalised data (|G| = 1 at ω̂ = 1): matched in
    gain, and the dissertation's ``1/s^½`` (coefficient ``dissertation_coef`` in these units)
    unless it is the same; ``nn`` numerator coefficients (zero) follow the denominator's."""
    half = int(np.argmin(np.abs(orders - 0.5)))
    starts = []
    for coef in dict.fromkeys((1.0, dissertation_coef)):  # b1 = 0, a1 = −1, a_½ = 1 raw
        theta = np.zeros(orders.size + nn)
        theta[half] = coef
        starts.append(theta)
    return starts


def fit_fractional_model(w: np.ndarray, g: np.ndarray,
                         resolution: str | float | Fraction = Fraction(1, 6),
                         max_order: str | float | Fraction = Fraction(13, 6),
                         numerator_orders: tuple[float, ...] = (0.0,),
                         tie_ratio: float = 0.8, max_iter: int = 2000,
                         orders: np.ndarray | None = None,
                         working_set_above: int = 40, weights: np.ndarray | None = None,
                         starts: Sequence[FitResult] = ()) -> FitResult:
    """Fit model (4.1) to ``G(jω)`` samples: convex starts, then SQP on eq. (4.2); see the module
    docstring.  ``orders`` replaces the grid built from ``resolution`` and ``max_order``.

    Grids with more than ``working_set_above`` coefficients (e.g. resolution 0.01) are solved by
    SQP on a working set of orders grown until the KKT conditions of the full grid hold (every
    absent order has ``∂J/∂d_k ≥ 0``): the same optimality conditions as SQP on all orders at
    once, at a cost set by the few orders present rather than by the grid.

    ``weights`` (one per point, ≥ 0, in the order given) make the cost ``Σ u_i |F_i − G_i|/|G_i|``
    (robust or coherence weighting, :mod:`.robust`); the reported ``J`` stays eq. (4.2), the
    weighted one is ``extra["J_weighted"]``.  ``starts`` are earlier fits on the same points
    whose orders lie on this grid and numerator (nested structures): they replace the half-order
    starts of the full grid.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response, in any order.
    resolution, max_order
        The order grid (:func:`order_grid`).
    numerator_orders
        The numerator's orders: finite, 0 first, increasing.
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.
    max_iter
        Most SLSQP iterations per run.
    orders
        The denominator's orders instead of the grid (finite, ≥ 0).
    working_set_above
        Grids with more coefficients are solved on a working set.
    weights
        Line weights ``u_i`` (one per point, ≥ 0, not all 0, in the order given).
    starts
        Earlier fits on the same points whose orders lie on this grid and numerator.

    Returns
    -------
    FitResult
        With ``extra["J_unpruned"]`` (J before pruning) and, when weighted,
        ``extra["J_weighted"]``.

    Raises
    ------
    InputDataError
        Unusable frequency-response data (:func:`check_frequency_response`).
    ConfigurationError
        Invalid weights, grid, orders or numerator orders, or a start whose orders are not on
        the grid.
    """
    if weights is not None:
        weights = np.asarray(weights, dtype=float)
        if weights.shape != np.shape(w) or not np.all(np.isfinite(weights)) \
                or np.any(weights < 0) or not np.any(weights > 0):
            raise ConfigurationError("weights must be finite, ≥ 0, not all 0, one per point")
        weights = weights[np.argsort(np.asarray(w, dtype=float))]
    w, g = check_frequency_response(w, g)
    grid = order_grid(resolution, max_order) if orders is None else np.asarray(orders, float)
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid < 0):
        raise ConfigurationError("orders must be a non-empty 1-D array of finite orders ≥ 0")
    num_orders = np.asarray(numerator_orders, dtype=float)
    if (num_orders.size == 0 or num_orders[0] != 0.0 or not np.all(np.diff(num_orders) > 0)
            or not np.isfinite(num_orders[-1])):
        raise ConfigurationError("numerator_orders must be finite, start at 0 and increase")

    omega0 = float(np.exp(np.mean(np.log(w))))
    w_hat = w / omega0
    # J is invariant to a common gain, the optimiser is not: fit G/|G(ω₀)| and scale back.
    gain = _gain_at_centre(w_hat, g)
    problem = FitProblem(w_hat, g / gain, grid, num_orders, weights)
    solver = _Solver(problem, grid, gain * omega0**0.5, max_iter, working_set_above)
    solver.top_starts = [_theta_of(fit, grid, num_orders, omega0, gain) for fit in starts]
    theta, j_weighted = solver.solve(np.arange(grid.size))
    fit = _result(theta, grid, num_orders, omega0, gain, w, g, tie_ratio, solver.iterations,
                  solver.starts)
    fit.extra["J_unpruned"] = float(solver.unpruned_j)
    if weights is not None:
        fit.extra["J_weighted"] = float(j_weighted)
    return fit


def _theta_of(fit: FitResult, grid: np.ndarray, num_orders: np.ndarray, omega0: float,
              gain: float) -> np.ndarray:
    """θ (normalised units, numerator constant 1) of an earlier fit, embedded in this grid and
    numerator: the inverse of the mapping in :func:`_result`."""
    theta = np.zeros(grid.size + num_orders.size - 1)
    scale = gain / fit.numerator_coefficients[0]
    for alpha, c in zip(fit.orders, fit.coefficients, strict=True):
        if c > 0:
            theta[_position(grid, alpha)] = c * omega0**alpha * scale
    for beta, c in zip(fit.numerator_orders[1:], fit.numerator_coefficients[1:], strict=True):
        if c > 0:
            theta[grid.size - 1 + _position(num_orders, beta)] = c * omega0**beta * scale / gain
    return theta


def _position(values: np.ndarray, x: float) -> int:
    i = int(np.argmin(np.abs(values - x)))
    if abs(values[i] - x) > 1e-9:
        raise ConfigurationError(f"start order {x:g} is not on the grid")
    return i


NESTED_RESOLUTIONS = (Fraction(1, 10), Fraction(1, 6))
"""A grid of more than ``working_set_above`` coefficients that contains the grid of one of these
resolutions (same top order rounded down) also starts from that grid's own fit, so a finer grid
never ends with a higher J than these coarser ones on the same data."""

PRUNE_SHARE = 1e-2
"""A term whose size ``|c_k ŝ^{α_k}|`` stays below this fraction of ``Σ_m |c_m ŝ^{α_m}|`` (its
polynomial's terms) at every frequency of the band is dropped if J allows (see ``_prune``)."""

PRUNE_J_RTOL = 1e-2
"""Dropping negligible terms (and re-fitting the rest) may raise J by this fraction at most."""


class _Solver:
    """Starts, SQP and pruning on sub-grids of one :class:`FitProblem` (indices into the grid)."""

    def __init__(self, problem: FitProblem, grid: np.ndarray, dissertation_coef: float,
                 max_iter: int, working_set_above: int) -> None:
        self.problem = problem
        self.grid = grid
        self.dissertation_coef = dissertation_coef
        self.max_iter = max_iter
        self.working_set_above = working_set_above
        self.nn = problem.num_stack.shape[1]
        self.iterations = 0
        self.starts = 0
        self.unpruned_j = np.inf
        """J of the best model before pruning, of the last grid solved (the full one at the end)."""
        self._solved: dict[bytes, tuple[np.ndarray, float]] = {}
        self.top_starts: list[np.ndarray] = []
        """Further starts (θ on the full grid) for the full grid only (nested structures)."""

    def solve(self, den_idx: np.ndarray) -> tuple[np.ndarray, float]:
        """The best model on the orders ``grid[den_idx]`` (θ on the full grid, its J)."""
        key = den_idx.tobytes()
        if key in self._solved:
            return self._solved[key]
        sub = self.problem.restricted(den_idx)
        orders = self.grid[den_idx]
        large = den_idx.size + self.nn + 1 > self.working_set_above
        starts = [self._embed(den_idx, self._convex_start(sub))]
        if den_idx.size == self.problem.nd:
            starts += self.top_starts
        if large:
            starts += [self.solve(nested)[0] for nested in self._nested(den_idx)]
        elif not (self.top_starts and den_idx.size == self.problem.nd):
            # the half-order starts, unless an earlier (nested) fit starts the full grid
            starts += [self._embed(den_idx, t)
                       for t in _starts(orders, self.nn, self.dissertation_coef)]
        candidates = [self._clean(theta0) for theta0 in starts]
        if large:  # working-set SQP is the expensive part: refine the best start only
            candidates.sort(key=lambda c: c[1])
            candidates = candidates[:1]
        for theta0, _ in list(candidates):
            self.starts += 1
            candidates.append(self._clean(self._sqp(theta0, den_idx, large)))
        best_theta, best_j = min(candidates, key=lambda c: c[1])
        # SLSQP restarted from its own end point (a fresh Hessian estimate) gets further down the
        # flat bottom of J; without it, data that differ by rounding alone end visibly apart
        support = np.flatnonzero(best_theta[: self.problem.nd] > 0) if large else den_idx
        polished, nit = refine(self.problem, best_theta, self.max_iter, support)
        self.iterations += nit
        polished, j_polished = self._clean(polished)
        if j_polished < best_j:
            best_theta, best_j = polished, j_polished
        self.unpruned_j = best_j
        theta, j = self._prune(best_theta, best_j)
        if large:  # never worse than a nested grid's own (readable) fit
            nested = [self.solve(idx) for idx in self._nested(den_idx)]
            theta, j = min([(theta, j), *nested], key=lambda t: t[1])
        self._solved[key] = (theta, j)
        return theta, j

    def _embed(self, den_idx: np.ndarray, theta_sub: np.ndarray) -> np.ndarray:
        theta = np.zeros(self.problem.nd + self.nn)
        theta[den_idx] = theta_sub[: den_idx.size]
        theta[self.problem.nd:] = theta_sub[den_idx.size:]
        return theta

    def _convex_start(self, sub: FitProblem) -> np.ndarray:
        return equation_error_fit(sub.columns(sub.den_stack), sub.columns(sub.num_stack), sub.g,
                                  lambda theta: sub(theta)[0], line_weights=sub.line_weights)[0]

    def _nested(self, den_idx: np.ndarray) -> list[np.ndarray]:
        """Index sets of the NESTED_RESOLUTIONS grids contained in ``grid[den_idx]``."""
        orders = self.grid[den_idx]
        out = []
        for res in NESTED_RESOLUTIONS:
            coarse = np.array([float(i * res) for i in range(int(orders.max() / res) + 1)])
            hit = np.flatnonzero(np.isin(orders, coarse))
            if 2 <= hit.size == coarse.size < den_idx.size:
                out.append(den_idx[hit])
        return out

    def _sqp(self, theta0: np.ndarray, den_idx: np.ndarray, large: bool) -> np.ndarray:
        solve = _working_set_sqp if large else refine
        theta, nit = solve(self.problem, theta0, self.max_iter, den_idx)
        self.iterations += nit
        return theta

    def _clean(self, theta: np.ndarray) -> tuple[np.ndarray, float]:
        """Zero the terms below ACTIVE_THRESHOLD (SQP's crumbs, 1e-16 s^(21/20) …); with J."""
        theta = theta.copy()
        den_terms, num_terms = self.problem.term_sizes(theta)
        theta[: self.problem.nd][_below(den_terms, ACTIVE_THRESHOLD)] = 0.0
        theta[self.problem.nd:][_below(num_terms, ACTIVE_THRESHOLD)[1:]] = 0.0
        return theta, self.problem(theta)[0]

    def _prune(self, theta: np.ndarray, j: float) -> tuple[np.ndarray, float]:
        """Drop the terms below PRUNE_SHARE one at a time, smallest first, re-fitting the rest
        each time, as long as J stays within PRUNE_J_RTOL of the unpruned ``j``."""
        p = self.problem
        limit = j * (1 + PRUNE_J_RTOL)
        den_terms, num_terms = p.term_sizes(theta)
        share = np.concatenate([_max_share(den_terms), _max_share(num_terms)[1:]])
        for k in np.argsort(share):
            if not (theta[k] > 0 and share[k] < PRUNE_SHARE):
                continue
            trial = theta.copy()
            trial[k] = 0.0
            keep = np.flatnonzero(trial[: p.nd] > 0)
            if keep.size == 0:
                continue
            refit, nit = refine(p, trial, self.max_iter, keep)
            self.iterations += nit
            refit, j_refit = self._clean(refit)
            if j_refit <= limit:
                theta, j = refit, j_refit
        return theta, j


def _max_share(terms: np.ndarray) -> np.ndarray:
    """Each column's largest fraction of its row sum over the band (``terms``: nf × n sizes)."""
    total = terms.sum(axis=1, keepdims=True)
    return np.max(terms / np.where(total > 0, total, 1.0), axis=0)


def _below(terms: np.ndarray, share: float) -> np.ndarray:
    """Columns of ``terms`` (nf × n, term sizes) below ``share`` of their row sum everywhere."""
    return _max_share(terms) < share


def refine(problem: FitProblem, theta0: np.ndarray, max_iter: int,
           den_idx: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """SLSQP on J from ``theta0`` over the denominator orders ``den_idx`` (default all) and the
    numerator terms, bounds ``θ ≥ 0``.

    Parameters
    ----------
    problem
        The cost.
    theta0
        The start on the full grid.
    max_iter
        Most SLSQP iterations.
    den_idx
        The denominator orders that may be non-zero (None: all).

    Returns
    -------
    tuple
        θ on the full grid (the others 0, clipped at 0) and the iteration count.
    """
    if den_idx is None:
        den_idx = np.arange(problem.nd)
    idx = np.concatenate([den_idx, np.arange(problem.nd, theta0.size)])
    x, nit = slsqp_one(problem.restricted(den_idx), theta0[idx], max_iter)
    theta = np.zeros_like(theta0)
    theta[idx] = x
    return theta, nit


def _working_set_sqp(problem: FitProblem, theta0: np.ndarray, max_iter: int, allowed: np.ndarray,
                     add_per_round: int = 8, max_rounds: int = 40) -> tuple[np.ndarray, int]:
    """SLSQP restricted to a working set ``W`` ⊂ ``allowed``; grow ``W`` by the absent allowed
    coefficients with the most negative gradient until none is negative (KKT of the
    bound-constrained problem on ``allowed``)."""
    theta = np.clip(theta0, 0.0, None)
    may_enter = np.zeros(problem.nd, dtype=bool)
    may_enter[allowed] = True
    total = 0
    work = np.flatnonzero(theta[: problem.nd] > 0)
    for _ in range(max_rounds):
        theta, nit = refine(problem, theta, max_iter, work)
        total += nit
        j, grad = problem(theta)
        absent = np.flatnonzero(may_enter & (theta[: problem.nd] == 0))
        violating = absent[grad[absent] < -1e-7 * max(1.0, j)]
        work = np.flatnonzero(theta[: problem.nd] > 0)
        if violating.size == 0:
            break
        add = violating[np.argsort(grad[violating])][:add_per_round]
        work = np.union1d(work, add)
    return theta, total


def _result(theta: np.ndarray, grid: np.ndarray, num_orders: np.ndarray, omega0: float,
            gain: float, w: np.ndarray, g: np.ndarray, tie_ratio: float, iterations: int,
            starts: int) -> FitResult:
    nd = grid.size
    d_hat = theta[:nd].copy()
    n_hat = np.concatenate([[1.0], theta[nd:]])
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
