"""Convex starting points for the fractional fit: the equation-error form of model (4.1).

For fixed orders the model is ``F = N/D`` with ``D(s) = Σ_k d_k s^{α_k}`` (``d_k ≥ 0``) and
``N(s) = 1 + Σ_j n_j s^{β_j}`` (``n_j ≥ 0``).  Its relative output error at ``s_i = jω_i``

    e_i = (F_i − G_i) / |G_i| = (N_i − G_i D_i) / (D_i |G_i|)

has a numerator that is *linear* in ``θ = (d, n)``.  For fixed weights ``u_i`` the weighted
equation error ``Σ_i u_i |N_i − G_i D_i|²`` is therefore a non-negative least-squares problem,
convex, and Lawson–Hanson NNLS returns its global minimum.  Two classical re-weightings turn it
into the cost the fit is judged by, J = Σ_i |e_i| (eq. 4.2):

* Sanathanan & Koerner (1963, IEEE Trans. Autom. Control 8:56): divide by the previous
  denominator, ``u_i ∝ 1/(|D_i^{(m−1)}| |G_i|)²``, so the weighted equation error approaches the
  output error ``e_i``;
* iteratively re-weighted least squares for the L1 norm (e.g. Björck 1996, *Numerical Methods
  for Least Squares Problems*, §4.5): a further factor ``1/|e_i^{(m−1)}|``, so that
  ``Σ |e_i|² / |e_i^{(m−1)}| → Σ |e_i|``.

The first iterate (``u_i = 1``) already minimises ``Σ |N_i − G_i D_i|²``, which is zero at the
true model whenever the data are exact and the true orders are on the grid: any θ ≥ 0 with zero
equation error reproduces G at every line, so exact in-model data give J = 0 up to rounding,
on any band, without a starting guess.  The later iterates are not guaranteed to decrease J
(Sanathanan–Koerner fixed points are not stationary points of J), so the iterate with the lowest
J is returned; the SQP refinement in :mod:`.fit` starts from it.

Columns ``ŝ^α`` span many decades on a wide band; NNLS runs on unit-norm columns (the solution
is scaled back), which removes that conditioning from the active-set steps.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import nnls

__all__ = ["equation_error_fit"]


def equation_error_fit(den_cols: np.ndarray, num_cols: np.ndarray, g: np.ndarray,
                       cost: Callable[[np.ndarray], float], iterations: int = 12,
                       tol: float = 1e-12, line_weights: np.ndarray | None = None
                       ) -> tuple[np.ndarray, float]:
    """The re-weighted NNLS iterates described above, and the best of them.

    Parameters
    ----------
    den_cols
        ``ŝ_i^{α_k}`` (nf × nd).
    num_cols
        The numerator's extra columns ``ŝ_i^{β_j}`` (nf × nn; the constant 1 is fixed).
    g
        The data ``G_i``.
    cost
        ``cost(θ)``: the fit's J of ``θ = (d, n)``.
    iterations
        Most iterates.
    tol
        Stop once J falls below it.
    line_weights
        ``u_i`` of a cost ``Σ u_i |e_i|``: they multiply every iterate's weights (None: 1).

    Returns
    -------
    tuple
        ``(θ, J(θ))`` of the iterate with the lowest J.

    Notes
    -----
    Iterate ``m`` solves ``min_{θ ≥ 0} Σ_i u_i^{(m)} |N_i − G_i D_i|²`` by Lawson–Hanson NNLS
    on unit-norm columns, with ``u^{(1)} = 1`` and ``u_i^{(m)} ∝ 1/((|D_i^{(m−1)}| |G_i|)²
    |e_i^{(m−1)}|)`` (Sanathanan & Koerner 1963 times the L1 IRLS factor, Björck 1996 §4.5;
    module docstring).  It also stops when an iterate repeats the previous one.
    """
    nd = den_cols.shape[1]
    # equation error N − G·D = 1 + num_cols·n − (G ∘ den_cols)·d
    cols = np.hstack([g[:, None] * den_cols, -num_cols])
    real = np.vstack([cols.real, cols.imag])
    rhs = np.concatenate([np.ones(g.size), np.zeros(g.size)])
    norms = np.linalg.norm(real, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    scaled = real / norms
    abs_g = np.abs(g)

    line = np.ones(g.size) if line_weights is None else np.asarray(line_weights, dtype=float)
    weights = line / line.max()
    best_theta, best_j = None, np.inf
    previous = None
    for _ in range(iterations):
        root = np.sqrt(np.concatenate([weights, weights]))
        x, _ = nnls(scaled * root[:, None], rhs * root, maxiter=50 * scaled.shape[1])
        theta = x / norms
        j = cost(theta)
        if j < best_j:
            best_theta, best_j = theta, j
        if best_j < tol or (previous is not None and np.allclose(theta, previous, rtol=1e-9,
                                                                 atol=0.0)):
            break
        previous = theta
        den = den_cols @ theta[:nd]
        num = 1.0 + num_cols @ theta[nd:]
        rel = np.abs(num - g * den) / np.maximum(np.abs(den) * abs_g, 1e-300)
        floor = max(1e-8 * float(rel.max()), 1e-300)
        weights = line / (np.maximum(np.abs(den) * abs_g, 1e-300) ** 2 * np.maximum(rel, floor))
        weights /= weights.max()
    assert best_theta is not None
    return best_theta, best_j
