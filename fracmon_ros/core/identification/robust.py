"""Line weights for measured data: coherence weights and robust (IRLS) down-weighting.

The fit minimises ``J_u = Σ_i u_i |F_i − G_i| / |G_i|`` (eq. 4.2 with line weights ``u_i``).

**Coherence.** An FRF estimated by averaging ``n_d`` records has the random relative error
``ε_i = √(1 − γ_i²) / (|γ_i| √(2 n_d))`` (Bendat & Piersol 2010, *Random Data*, eq. 9.90), ``γ_i²``
the ordinary coherence at line ``i``.  Weighting each relative error by ``1/ε_i`` gives

    u_i ∝ |γ_i| / √(1 − γ_i²),   γ_i² clipped to [0, COHERENCE_CAP],

scaled so the largest is 1 (``n_d`` is common to all lines and drops out).  A line of coherence
0 has weight 0 (it carries no information); the cap keeps one perfect line from taking all the
weight.

**Robust re-weighting.** A few wild lines (a resonance of the fixture, an inductive or noisy top of
the band) should not set the model.  After a fit, with per-line errors ``e_i = |F_i − G_i|/|G_i|``
and their median ``m``, lines are re-weighted by the Huber rule on the L1 cost

    h_i = min(1, HUBER_C · m / e_i),

and the fit is repeated (iteratively re-weighted, at most ROBUST_ITERATIONS times, until the set
of down-weighted lines stops changing).  The total cost ``Σ h_i e_i`` then grows like ``e`` up to
``HUBER_C·m`` and no faster than a constant beyond (each wild line's influence is capped).
HUBER_C = 10.  For residuals that are complex Gaussian noise ``|e|`` is Rayleigh distributed,
whose median is 1.18 σ: 3 medians (3.5 σ) would already be passed by a noise-only line with
probability only ``exp(−3.5²/2) ≈ 0.2 %``.  Measured spectra are not noise-limited, though: the
model's systematic misfit makes the per-line errors of good lines reach 5–8 medians on the real
spectra of ``benchmarks/data/measured`` (at the band edges), and cutting those lines raised the
relative RMS error there by up to 15 %.  At 10 medians only lines far outside the rest move: a
line off by a factor of 2, a sign or a phase of 30° on a fit of 1 % error.
"""

from __future__ import annotations

import numpy as np

__all__ = ["COHERENCE_CAP", "HUBER_C", "ROBUST_ITERATIONS", "coherence_weights",
           "huber_weights"]

COHERENCE_CAP = 0.999
"""Coherence above this counts as this (weight at most ≈ 22× that of γ² = 0.5)."""

HUBER_C = 10.0
"""Lines with an error above this many medians of all lines' errors are down-weighted."""

ROBUST_ITERATIONS = 3
"""Re-weighted fits after the first one, at most."""


def coherence_weights(coherence: np.ndarray) -> np.ndarray:
    """``u_i ∝ |γ_i| / √(1 − γ_i²)`` from the coherence ``γ_i²`` (values in [0, 1]), max 1.

    Parameters
    ----------
    coherence
        ``γ_i²`` per line, clipped to [0, :data:`COHERENCE_CAP`].

    Returns
    -------
    ndarray
        Weights scaled so the largest is 1 (all 0 when every coherence is 0).

    Notes
    -----
    The inverse of the random relative error ``ε_i = √(1 − γ_i²) / (|γ_i| √(2 n_d))`` of an
    averaged FRF (Bendat & Piersol 2010, eq. 9.90); ``n_d`` drops out.
    """
    gamma2 = np.clip(np.asarray(coherence, dtype=float), 0.0, COHERENCE_CAP)
    u = np.sqrt(gamma2 / (1.0 - gamma2))
    top = float(u.max())
    return u / top if top > 0 else u


def huber_weights(errors: np.ndarray) -> np.ndarray:
    """``min(1, HUBER_C · median(e) / e_i)`` for per-line errors ``e_i ≥ 0``.

    Parameters
    ----------
    errors
        ``e_i = |F_i − G_i|/|G_i|`` per line.

    Returns
    -------
    ndarray
        The Huber weights on the L1 cost (module docstring); all 1 when the median is 0.
    """
    e = np.asarray(errors, dtype=float)
    limit = HUBER_C * float(np.median(e))
    if limit <= 0:
        return np.ones_like(e)
    return np.minimum(1.0, limit / np.maximum(e, 1e-300))
