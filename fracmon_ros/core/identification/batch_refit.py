"""Many warm-started refits at once: the bootstrap replicates as array computations.

A bootstrap (:mod:`~fracmon_ros.core.identification.uncertainty`) refits the same model on the
same lines to ``B`` noisy copies of the data, each from the point estimate's solution.  One
optimiser run per replicate spends most of its time in Python overhead on arrays of a few dozen
numbers; here all replicates take their steps together.

**Grid model** (:func:`slsqp_many`, :func:`grid_cost`).  ``J(θ) = Σ_i |r_i|``,
``r_i = (F_i − G_i)/|G_i|``, ``F_i = 1/Σ_k θ_k C_ik`` (``C_ik = ŝ_i^{α_k}``, numerator 1; eq. 4.2
of :mod:`~fracmon_ros.core.identification.fit`), ``θ ≥ 0``, gradient
``∂J/∂θ_k = Σ_i Re(ū_i a_ik)`` with ``u_i = r_i/|r_i|``, ``a_ik = −F_i² C_ik/|G_i|``.  J is
not smooth where a residual vanishes, and its minima often sit there, so the solver stays
scipy's SLSQP (Kraft 1988), the one the fit uses: its reverse-communication step
(``scipy.optimize._slsqplib.slsqp``, the routine ``minimize(method="SLSQP")`` loops over) is
called for each replicate in turn, and the function values and gradients every replicate asks
for in a round are computed in one array operation.  Each replicate thus follows SLSQP's own
iterations; only the rounding of J and its gradient (a matrix product instead of matrix-vector
products) can differ in the last bits.  :func:`slsqp_one` is the same loop for one problem, which
the fit's own SLSQP runs (``fit.refine``) use: ``minimize``'s iterations to the bit, without the
wrappers it puts around every evaluation (about a third of a small fit's time).

**One-term continuous model** (:func:`refit_continuous`): the weighted log residuals of
:mod:`~fracmon_ros.core.identification.continuous` (eq. 2 there), ``θ = (ln N, ln c₀, ln c₁,
α₁)``, minimised by Levenberg–Marquardt on the stacked Gauss–Newton systems ``(JᵀJ + λ
diag JᵀJ) δ = −Jᵀr`` (Moré, *The Levenberg–Marquardt algorithm: implementation and theory*,
1978), each replicate with its own λ (÷10 after a step that lowers χ², ×10 otherwise), until a
step changes χ² by less than 1e−15 relative.  A smooth least-squares problem with a unique
minimum next to the warm start: the same minimum ``least_squares`` (trust-region reflective)
finds.  A replicate whose step would leave the box of ``least_squares``, or that does not
finish, is reported as not converged (the caller refits it the one-at-a-time way).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize._slsqplib import slsqp as _slsqp_step

__all__ = ["BatchResult", "grid_cost", "slsqp_one", "slsqp_many", "refit_continuous"]

_BAD_COST = 1e6  # as fit._BAD_COST
_LAMBDA_MAX = 1e12


@dataclass(frozen=True)
class BatchResult:
    """Solutions ``theta`` (B × n), their cost (J or χ²) and which replicates converged.

    Attributes
    ----------
    theta
        One solution per replicate (B × n).
    cost
        Its J (grid model) or χ² (continuous model) (B).
    converged
        Per replicate: it converged (else the caller refits it one at a time) (B).
    """


    theta: np.ndarray
    cost: np.ndarray
    converged: np.ndarray


def grid_cost(den_stack: np.ndarray, g: np.ndarray, inv_abs_g: np.ndarray, theta: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """J (B) and ∂J/∂θ (B × nd) of the grid model (module docstring) for each row of ``theta``
    with its row of ``g``.

    ``den_stack`` is ``[Re C; Im C]`` (2 nf × nd) as
    :class:`~fracmon_ros.core.identification.fit.FitProblem` keeps it; the arithmetic is that of
    ``FitProblem.__call__`` row by row (a trial point at a zero denominator gets the same large
    cost and a finite gradient).

    Parameters
    ----------
    den_stack
        ``[Re C; Im C]``, ``C_ik = ŝ_i^{α_k}`` (2 nf × nd).
    g
        One response per replicate (B × nf).
    inv_abs_g
        ``1/|G_i|`` (line weights included), broadcast against ``g``.
    theta
        One point per replicate (B × nd).

    Returns
    -------
    tuple of ndarray
        ``J`` (B) and ``∂J/∂θ`` (B × nd).
    """
    nf = g.shape[1]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        stacked = theta @ den_stack.T
        den = stacked[:, :nf] + 1j * stacked[:, nf:]
        den = np.where(den == 0, 1e-300, den)
        f = 1.0 / den
        r = (f - g) * inv_abs_g
        mag = np.abs(r)
        j = mag.sum(axis=1)
        nonzero = mag > 0
        unit = np.where(nonzero, np.conj(r) / np.where(nonzero, mag, 1.0), 0.0) * inv_abs_g
        v = unit * (-f / den)
        grad = np.concatenate([v.real, -v.imag], axis=1) @ den_stack
    bad = ~np.isfinite(j) | ~np.isfinite(grad).all(axis=1)
    if bad.any():
        j = np.where(bad, _BAD_COST, j)
        grad = np.where(bad[:, None], np.nan_to_num(grad, nan=0.0, posinf=0.0, neginf=0.0),
                        grad)
    return j, grad


_EVALUATE, _AGAIN, _DONE = 0, 1, 2


class _SlsqpRun:
    """One SLSQP run (scipy's, bounds ``x ≥ 0``, no constraints) by reverse communication:
    :meth:`step` takes ``f`` and ``∂f/∂x`` at :attr:`at` and says what SLSQP needs next.

    ``x`` (1-D float array, clipped at 0 by the caller) is SLSQP's iterate, updated in place;
    the state and workspace are those ``minimize(method="SLSQP")`` allocates for it."""

    __slots__ = ("state", "x", "at", "c", "d", "mult", "xl", "xu", "buffer", "indices")

    def __init__(self, x: np.ndarray, max_iter: int, ftol: float) -> None:
        n = x.size
        self.state = {"acc": ftol, "alpha": 0.0, "f0": 0.0, "gs": 0.0, "h1": 0.0, "h2": 0.0,
                      "h3": 0.0, "h4": 0.0, "t": 0.0, "t0": 0.0, "tol": 10.0 * ftol,
                      "exact": 0, "inconsistent": 0, "reset": 0, "iter": 0,
                      "itermax": int(max_iter), "line": 0, "m": 0, "meq": 0, "mode": 0, "n": n}
        self.x = x
        self.at = x.copy()
        self.c, self.d = np.zeros((1, n), order="F"), np.zeros(1)
        self.mult = np.zeros(2 * n + 2)
        self.xl, self.xu = np.zeros(n), np.full(n, np.nan)
        self.buffer = np.zeros(n * (n + 1) // 2 + 8 * n * n + 35 * n + 28 + 2 * n * (n + 1))
        self.indices = np.zeros(2 * n + 2, dtype=np.int32)

    def step(self, f: float, grad: np.ndarray) -> int:
        """One call of SLSQP's step with ``f``, ``grad`` at :attr:`at`: ``_EVALUATE`` (f and
        ∂f/∂x are wanted at :attr:`at`, now set to the new iterate), ``_AGAIN`` (call again
        with the same values) or ``_DONE``."""
        _slsqp_step(self.state, f, grad, self.c, self.d, self.x, self.mult, self.xl, self.xu,
                    self.buffer, self.indices)
        mode = self.state["mode"]
        # f at a new point (mode 1), or the gradient at a point not yet evaluated (-1);
        # minimize's memoised function evaluates exactly these
        if mode == 1 or (mode == -1 and not (self.x == self.at).all()):
            self.at[:] = self.x
            return _EVALUATE
        return _AGAIN if mode == -1 else _DONE

    @property
    def iterations(self) -> int:
        return int(self.state["iter"])


def slsqp_one(fun: Callable[[np.ndarray], tuple[float, np.ndarray]], x0: np.ndarray,
              max_iter: int, ftol: float = 1e-13) -> tuple[np.ndarray, int]:
    """SLSQP from ``x0`` with bounds ``x ≥ 0``: ``fun(x)`` returns f and ∂f/∂x.  The iterations
    of ``scipy.optimize.minimize(fun, x0, jac=True, method="SLSQP", bounds=[(0, None)] * n,
    options={"maxiter": max_iter, "ftol": ftol})`` without its per-evaluation wrappers.

    Parameters
    ----------
    fun
        ``fun(x)``: f and ∂f/∂x at ``x``.
    x0
        The start, clipped at 0.
    max_iter
        Most SLSQP iterations.
    ftol
        SLSQP's ``ftol``.

    Returns
    -------
    tuple
        The solution (clipped at 0) and the iteration count.

    Notes
    -----
    Kraft's SLSQP (Kraft 1988) by scipy's reverse-communication step (module docstring).
    """
    x = np.clip(np.array(x0, dtype=float), 0.0, None)
    run = _SlsqpRun(x, max_iter, ftol)
    f, grad = fun(run.at)
    while (what := run.step(f, grad)) != _DONE:
        if what == _EVALUATE:
            f, grad = fun(run.at)
    return np.clip(x, 0.0, None), run.iterations


def slsqp_many(cost: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
               x0: np.ndarray, max_iter: int, ftol: float = 1e-13) -> tuple[np.ndarray, np.ndarray]:
    """:func:`slsqp_one` from every row of ``x0`` (B × n), all rows stepped together:
    ``cost(rows, x)`` returns f (k) and ∂f/∂x (k × n) of the rows ``rows`` at ``x`` (k × n),
    called once per round for every row that needs an evaluation.  Each row takes exactly the
    iterations :func:`slsqp_one` (and ``minimize``) takes on it.

    Parameters
    ----------
    cost
        ``cost(rows, x)``: f (k) and ∂f/∂x (k × n) of the replicates ``rows`` at ``x``.
    x0
        The starts (B × n), clipped at 0.
    max_iter
        Most SLSQP iterations per row.
    ftol
        SLSQP's ``ftol``.

    Returns
    -------
    tuple of ndarray
        The solutions (B × n, clipped at 0, as ``fit.refine`` does) and each row's iteration
        count (B).

    Notes
    -----
    Kraft's SLSQP (Kraft 1988) by scipy's reverse-communication step, called for each live row
    in turn; the function values and gradients the rows ask for in a round are evaluated in one
    call of ``cost`` (module docstring).
    """
    b = x0.shape[0]
    x = np.clip(np.array(x0, dtype=float), 0.0, None)
    runs = [_SlsqpRun(row, max_iter, ftol) for row in x]  # rows of x, updated in place
    fx, gx = cost(np.arange(b), x.copy())
    fx, gx = np.array(fx, dtype=float), np.array(gx, dtype=float)
    g_rows = list(gx)
    live = list(range(b))
    while live:
        need, still = [], []
        for i in live:
            what = runs[i].step(fx[i], g_rows[i])
            if what == _EVALUATE:
                need.append(i)
            if what != _DONE:
                still.append(i)
        if need:
            fx[need], gx[need] = cost(np.asarray(need), x[need])
        live = still
    return np.clip(x, 0.0, None), np.array([run.iterations for run in runs])


def _continuous_residuals(log_s: np.ndarray, log_g: np.ndarray, inv_m: np.ndarray,
                          inv_p: np.ndarray, theta: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Residuals (B × 2nf), χ² (B) and the complex ``(c₀, c₁ŝ^α, D)`` parts of eq. (2) of
    :mod:`~fracmon_ros.core.identification.continuous` for the one-term model."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        c0 = np.exp(theta[:, 1])[:, None]
        t1 = np.exp(theta[:, 2])[:, None] * np.exp(log_s[None, :] * theta[:, 3:4])
        den = c0 + t1
        d = theta[:, :1] - np.log(den) - log_g
        res = np.concatenate([d.real * inv_m, np.angle(np.exp(1j * d.imag)) * inv_p], axis=1)
        chi2 = np.sum(res * res, axis=1)
    return res, chi2, np.stack([np.broadcast_to(c0, den.shape), t1, den])


def refit_continuous(log_s: np.ndarray, log_g: np.ndarray, inv_m: np.ndarray,
                     inv_p: np.ndarray, theta0: np.ndarray, lower: np.ndarray,
                     upper: np.ndarray, max_iter: int = 200) -> BatchResult:
    """Least squares of the one-term model's weighted log residuals for each row of ``log_g``
    (B × nf, ``ln Ĝ``) from ``theta0`` (B × 4), inside the box ``lower ≤ θ ≤ upper``.

    ``log_s`` is ``ln ŝ`` (nf), ``inv_m``/``inv_p`` the per-line weights ``1/σ`` (nf).

    Parameters
    ----------
    log_s
        ``ln ŝ`` of the lines (nf).
    log_g
        ``ln Ĝ`` of each replicate (B × nf).
    inv_m, inv_p
        Per-line weights ``1/σ_m`` and ``1/σ_φ`` (nf).
    theta0
        Warm starts ``(ln N, ln c₀, ln c₁, α₁)`` (B × 4).
    lower, upper
        The box (4 each).
    max_iter
        Most Levenberg–Marquardt steps.

    Returns
    -------
    BatchResult
        ``theta`` (B × 4), ``cost`` = χ² and ``converged``: False for a replicate whose step
        would leave the box, whose damping grew beyond 1e12, or that did not finish.

    Notes
    -----
    Levenberg–Marquardt (Moré 1978) on the stacked systems ``(JᵀJ + λ diag JᵀJ) δ = −Jᵀr``,
    each replicate with its own λ (÷10 after a step that lowers χ², ×10 otherwise), until a
    step changes χ² by less than 1e−15 relative (module docstring).
    """
    theta = np.array(theta0, dtype=float)
    b = theta.shape[0]
    lam = np.full(b, 1e-3)
    done = np.zeros(b, dtype=bool)
    ok = np.zeros(b, dtype=bool)
    res, chi2, parts = _continuous_residuals(log_s, log_g, inv_m, inv_p, theta)
    eye = np.eye(4)
    for _ in range(max_iter):
        live = np.flatnonzero(~done)
        if live.size == 0:
            break
        c0, t1, den = parts[:, live]
        jac_c = np.stack([np.ones_like(den), -c0 / den, -t1 / den, -t1 * log_s / den], axis=2)
        jac = np.concatenate([jac_c.real * inv_m[None, :, None],
                              jac_c.imag * inv_p[None, :, None]], axis=1)   # (L, 2nf, 4)
        jtj = np.swapaxes(jac, 1, 2) @ jac
        grad = np.einsum("bik,bi->bk", jac, res[live])
        diag = np.maximum(np.diagonal(jtj, axis1=1, axis2=2), 1e-300)
        system = jtj + eye * (lam[live, None] * diag)[:, None, :]
        try:
            step = np.linalg.solve(system, -grad[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            step = np.full((live.size, 4), np.nan)
        trial = theta[live] + step
        t_res, t_chi2, t_parts = _continuous_residuals(log_s, log_g[live], inv_m, inv_p, trial)
        inside = np.all((trial > lower) & (trial < upper), axis=1)
        better = np.isfinite(t_chi2) & (t_chi2 <= chi2[live])
        change = np.where(better, chi2[live] - t_chi2, np.inf)
        acc = live[better & inside]
        theta[acc], res[acc], chi2[acc] = trial[better & inside], t_res[better & inside], \
            t_chi2[better & inside]
        parts[:, acc] = t_parts[:, better & inside]
        lam[acc] /= 10.0
        lam[live[~better]] *= 10.0
        # a step that lowers χ² but leaves the box: least_squares would stop at the bound
        done[live[better & ~inside]] = True
        small = np.abs(grad).max(axis=1) * np.abs(step).max(axis=1) <= 1e-16 * np.maximum(
            chi2[live], 1e-300) + 1e-300
        conv = better & inside & ((change <= 1e-15 * chi2[live]) | small)
        ok[live[conv]] = True
        stuck = ~better & (lam[live] > _LAMBDA_MAX)
        done[live[conv | stuck]] = True
    return BatchResult(theta, chi2, ok)
