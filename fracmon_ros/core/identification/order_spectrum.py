"""The order spectrum: the local fractional order at every measured line.

For ``G(s) ∝ s^(−q)`` the phase is ``−q·90°`` and the magnitude falls ``20q`` dB per decade, so
two local orders can be read off the measured response line by line (Leyden 2018, §3.3; the
half-order tree has −45° and −10 dB/decade over a wide band):

    q_φ(ω_i) = −∠G(jω_i) / (π/2),                                                          (1)
    q_|G|(ω_i) = −d ln|G| / d ln ω |_{ω_i},                                                 (2)

The phase is unwrapped along the band, on the branch that puts the lowest line in (−270°, 90°].
(2) by second-order finite differences on the (non-uniform) log-frequency grid — central in the
interior, one-sided second-order at the two ends (``numpy.gradient``, ``edge_order=2``; first
order when there are only two lines).  The phase is unwrapped along the band.

Uncertainty (small-noise propagation of the per-line 1-σ ``σ_φ,i`` (rad) and ``σ_m,i``
(relative, = std of ln|G|)): ``std q_φ = σ_φ/(π/2)``; (2) is a linear combination
``Σ_j c_ij ln|G_j|`` of the finite-difference stencil, so ``std q_|G| = sqrt(Σ_j c_ij² σ_m,j²)``.

Where the two estimates agree the response is locally a power law of that order; comparing the
spectrum with a baseline shows *which band* moved (:func:`moved_band`): damage near the input
changes the order across most of the band, damage deep in the network only a narrow band at low
frequency.  :func:`fracmon_ros.figures.spectrum.plot_order_spectrum` draws it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError

__all__ = ["OrderSpectrum", "order_spectrum", "unwrapped_phase", "moved_band", "MovedBand"]


@dataclass(frozen=True, eq=False)
class OrderSpectrum:
    """Local orders (1) and (2) at ``frequencies`` (rad/s), with their 1-σ (NaN if unknown).

    Attributes
    ----------
    frequencies
        The lines, sorted (rad/s).
    phase_order
        ``q_φ`` of eq. (1).
    slope_order
        ``q_|G|`` of eq. (2) (NaN with one line).
    phase_order_std, slope_order_std
        Their 1-σ by small-noise propagation (NaN if unknown).
    """

    frequencies: np.ndarray
    phase_order: np.ndarray
    slope_order: np.ndarray
    phase_order_std: np.ndarray
    slope_order_std: np.ndarray

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            ``frequencies`` and ``local_order_phase``, ``local_order_slope`` with their
            ``_std``.
        """
        return {"frequencies": self.frequencies.tolist(),
                "local_order_phase": self.phase_order.tolist(),
                "local_order_slope": self.slope_order.tolist(),
                "local_order_phase_std": self.phase_order_std.tolist(),
                "local_order_slope_std": self.slope_order_std.tolist()}


def _gradient_matrix(x: np.ndarray) -> np.ndarray:
    """The linear map of :func:`_derivative` as a matrix, so its noise propagates exactly."""
    eye = np.eye(x.size)
    return np.column_stack([_derivative(eye[:, j], x) for j in range(x.size)])


def _derivative(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.gradient(y, x, edge_order=2 if x.size >= 3 else 1)


def unwrapped_phase(g: np.ndarray) -> np.ndarray:
    """``∠G`` unwrapped along the lines, on the branch that puts the first line in
    (−270°, 90°] (a compliance lags by 0 … 180° and more for masses).

    Parameters
    ----------
    g
        The response, in line order.

    Returns
    -------
    ndarray
        The phase (rad).
    """
    phase = np.unwrap(np.angle(np.asarray(g, dtype=complex)))
    if phase.size:
        phase = phase - 2 * np.pi * np.ceil((phase[0] - np.pi / 2) / (2 * np.pi))
    return phase


def order_spectrum(w: np.ndarray, g: np.ndarray, magnitude_std: np.ndarray | float | None = None,
                   phase_std: np.ndarray | float | None = None) -> OrderSpectrum:
    """Eqs. (1), (2) at every line of ``g`` (sorted by frequency); stds if noise is given.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response, in any order.
    magnitude_std
        Per-line relative magnitude 1-σ ``σ_m,i`` (= std of ln|G|; a scalar for all); None:
        unknown.
    phase_std
        Per-line phase 1-σ ``σ_φ,i`` (rad); None: unknown.

    Returns
    -------
    OrderSpectrum

    Raises
    ------
    InputDataError
        Frequencies and response of different shapes, a frequency not positive, a response not
        finite and non-zero, or a frequency twice.

    Notes
    -----
    ``std q_φ = σ_φ/(π/2)``; ``std q_|G| = sqrt(Σ_j c_ij² σ_m,j²)`` with ``c_ij`` the
    finite-difference stencil of (2) (module docstring; Leyden 2018, §3.3).
    """
    w = np.atleast_1d(np.asarray(w, dtype=float))
    g = np.atleast_1d(np.asarray(g, dtype=complex))
    if w.ndim != 1 or w.shape != g.shape:
        raise InputDataError("frequencies and response must be 1-D and the same length")
    if np.any(~np.isfinite(w)) or np.any(w <= 0) or np.any(~np.isfinite(g)) or np.any(g == 0):
        raise InputDataError("frequencies must be positive and the response finite and non-zero")
    order = np.argsort(w)
    w, g = w[order], g[order]
    if np.any(np.diff(w) == 0):
        raise InputDataError("frequencies must be distinct")
    phase_order = -unwrapped_phase(g) / (np.pi / 2)
    if w.size >= 2:
        x = np.log(w)
        slope_order = -_derivative(np.log(np.abs(g)), x)
    else:
        slope_order = np.full(w.shape, np.nan)
    nan = np.full(w.shape, np.nan)
    p_std = nan if phase_std is None else (
        np.broadcast_to(np.asarray(phase_std, float), w.shape)[order] / (np.pi / 2))
    if magnitude_std is None or w.size < 2:
        s_std = nan
    else:
        sm = np.broadcast_to(np.asarray(magnitude_std, float), w.shape)[order]
        c = _gradient_matrix(np.log(w))
        s_std = np.sqrt((c**2) @ (sm**2))
    return OrderSpectrum(w, phase_order, slope_order, np.asarray(p_std, float),
                         np.asarray(s_std, float))


@dataclass(frozen=True)
class MovedBand:
    """Lines where the local order moved by more than ``n_sigma`` (or ``tolerance``).

    Attributes
    ----------
    moved
        Boolean per line.
    low, high
        Band (rad/s) from the lowest to the highest moved line (NaN if none).
    fraction
        Fraction of the lines that moved.
    decades
        Width of the moved band in decades (0 for one line, NaN for none).
    largest_shift
        Largest |Δq| over the band (phase estimate).
    """

    moved: np.ndarray
    """Boolean per line."""
    low: float
    high: float
    """Band (rad/s) from the lowest to the highest moved line (NaN if none)."""
    fraction: float
    """Fraction of the lines that moved."""
    decades: float
    """Width of the moved band in decades (0 for one line, NaN for none)."""
    largest_shift: float
    """Largest |Δq| over the band (phase estimate)."""

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            Every field by name.
        """
        return {"moved": self.moved.tolist(), "low": self.low, "high": self.high,
                "fraction": self.fraction, "decades": self.decades,
                "largest_shift": self.largest_shift}


def moved_band(baseline: OrderSpectrum, current: OrderSpectrum, n_sigma: float = 4.0,
               tolerance: float = 0.01, use: str = "phase") -> MovedBand:
    """Which band moved: lines whose local order differs from the baseline by more than
    ``max(tolerance, n_sigma·sqrt(σ_b² + σ²))``.

    Parameters
    ----------
    baseline, current
        Order spectra on the same lines.
    n_sigma
        Standard errors a shift must exceed (an unknown σ counts as 0).
    tolerance
        Least shift that counts.
    use
        ``"phase"``, ``"slope"`` or ``"both"`` (either moved).

    Returns
    -------
    MovedBand

    Raises
    ------
    InputDataError
        The spectra are on different lines.
    ConfigurationError
        An unknown ``use``.
    """
    if baseline.frequencies.shape != current.frequencies.shape or not np.allclose(
            baseline.frequencies, current.frequencies):
        raise InputDataError("baseline and current order spectra are on different lines")
    if use not in ("phase", "slope", "both"):
        raise ConfigurationError(f"use {use!r} is not 'phase', 'slope' or 'both'")

    def flags(a: np.ndarray, b: np.ndarray, sa: np.ndarray, sb: np.ndarray) -> np.ndarray:
        se = np.sqrt(np.nan_to_num(sa) ** 2 + np.nan_to_num(sb) ** 2)
        return np.abs(b - a) > np.maximum(tolerance, n_sigma * se)

    fp = flags(baseline.phase_order, current.phase_order, baseline.phase_order_std,
               current.phase_order_std)
    fs = flags(baseline.slope_order, current.slope_order, baseline.slope_order_std,
               current.slope_order_std)
    moved = fp if use == "phase" else fs if use == "slope" else (fp | fs)
    w = current.frequencies
    shift = float(np.max(np.abs(current.phase_order - baseline.phase_order)))
    if not moved.any():
        return MovedBand(moved, float("nan"), float("nan"), 0.0, float("nan"), shift)
    lo, hi = float(w[moved].min()), float(w[moved].max())
    return MovedBand(moved, lo, hi, float(moved.mean()), float(np.log10(hi / lo)), shift)
