"""Frequency response under excitation nobody planned: H1 with Welch averaging, line selection.

When the force is broadband random or operational (a shaker driven by noise, an impact hammer,
disturbances), there is no plan and no period: the response is estimated from ``K`` overlapping
segments of ``L`` samples (Welch 1967, *IEEE Trans. Audio Electroacoust.* 15(2)).  Each segment
``k`` is detrended (mean removed), multiplied by a periodic Hann window ``w_n`` and transformed,

    F_k(b) = (2/Σw) Σ_n w_n f_{k,n} e^{−j2π b n/L},   X_k(b) likewise,   ω_b = 2π b/(L Δt),   (1)

(the same amplitude scale as the multisine's eq. (1) in :mod:`.frf`: a sine of amplitude ``A``
on bin ``b`` gives ``|F| = A``), and the **H1 estimator** and the **ordinary coherence** are

    Ĝ(b) = Σ_k X_k F_k* / Σ_k |F_k|²,   γ²(b) = |Σ_k X_k F_k*|² / (Σ_k |F_k|² Σ_k |X_k|²)    (2)

(Bendat & Piersol, *Random Data*, 4th ed. 2010, eqs. 9.12 and 9.13).  H1 is unbiased for noise
on the displacement only.  The normalised random error of ``|Ĝ|`` — and, in radians, the
standard deviation of its phase — is (Bendat & Piersol eq. 9.52)

    ε(b) = sqrt(1 − γ²) / (|γ| sqrt(2 n_d)),                                               (3)

with ``n_d`` the number of *independent* averages: 50 % overlapped Hann segments are correlated
(16.7 % overlap correlation, Harris 1978, *Proc. IEEE* 66(1), table 1), so
``n_d = K / (1 + 2 ρ²)`` with ``ρ = 0.167`` (a 5.6 % loss; exact for large ``K``).  The residual
``σ_X² = Σ_k |X_k − Ĝ F_k|² / (K − 1)`` is reported as the response's ``noise_variance`` (one
segment's line amplitude, in the units of eq. (1)).

**Which lines are fit.**  Only lines where the force put energy and the displacement follows it.
:func:`select_lines` keeps a line when

* its coherence ``γ² ≥ min_coherence`` (default 0.9).  For H1 the output SNR is a function of the
  coherence alone, ``|Ĝ|² S_FF / σ_X² = γ²/(1 − γ²) · (K − 1)/K`` (``S_FF = Σ_k|F_k|²/K``), so
  0.9 means an output SNR of about 9 (9.5 dB); and
* its **excitation level** ``S_FF`` is at most ``max_drop_db`` (default 20 dB) below the median
  ``S_FF`` of the lines that pass the coherence test: a line the force hardly excites is
  dominated by leakage from its neighbours (the Hann window's first sidelobe is at −31 dB) and
  by force-sensor noise, which biases H1 low;

inside an optional band; then at most ``lines_per_decade`` log-spaced lines are kept, so that
the dense high-frequency end of the linear DFT grid does not outweigh the low decades in the
fit.  The band actually used (first and last kept line) is part of the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.measurement.frf import FrequencyResponse, Hold, hold_response
from fracmon_ros.core.measurement.sliding import SlidingWindows

__all__ = ["HANN_OVERLAP_CORRELATION", "BroadbandEstimate", "BroadbandWindow", "LineSelection",
           "StreamingWelchFRF", "estimate_welch_frf", "select_lines"]

HANN_OVERLAP_CORRELATION = 0.167
"""Correlation of the spectra of two Hann-windowed segments that overlap by 50 % (Harris 1978)."""

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BroadbandEstimate:
    """A Welch H1 estimate and the force's auto-spectrum per line.

    Attributes
    ----------
    frf
        The response (``periods`` = segments averaged).
    force_power
        ``S_FF = Σ_k |F_k|² / K`` per line (force unit², the scale of eq. (1)).
    """

    frf: FrequencyResponse
    force_power: FloatArray


def _hann(length: int) -> FloatArray:
    """Periodic Hann window ``w_n = sin²(π n / L)`` (the one with exact 50 % overlap-add)."""
    return np.sin(np.pi * np.arange(length) / length) ** 2


def _segments(y: FloatArray, length: int, step: int) -> FloatArray:
    """``K × L`` view of the overlapping segments of ``y``, each with its mean removed."""
    starts = np.arange(0, y.size - length + 1, step)
    segs = y[starts[:, None] + np.arange(length)[None, :]]
    return segs - segs.mean(axis=1, keepdims=True)


def estimate_welch_frf(force: npt.ArrayLike, displacement: npt.ArrayLike, sample_period: float,
                       segment_samples: int, overlap: float = 0.5,
                       hold: Hold = None) -> BroadbandEstimate:
    """H1 estimate of ``X/F`` from unplanned excitation by Welch averaging (module docstring).

    Parameters
    ----------
    force, displacement
        The samples (1-D, one length, finite).
    sample_period
        ``Δt`` (s), > 0.
    segment_samples
        Segment length ``L`` (≥ 8); sets the resolution ``Δω = 2π/(L Δt)``.
    overlap
        Fraction two consecutive segments share, ``0 ≤ overlap < 1`` (the error formula (3)
        assumes 0.5 or 0).
    hold
        The sample-to-continuous hold divided out, as :func:`.frf.hold_response`.

    Returns
    -------
    BroadbandEstimate
        Lines are the DFT bins ``1 … L/2 − 1`` (no DC, no Nyquist).

    Raises
    ------
    InputDataError
        Signals not 1-D of one length, non-finite, or too short for 2 segments.
    ConfigurationError
        ``sample_period``, ``segment_samples`` or ``overlap`` out of range.

    Notes
    -----
    Eqs. (1)–(3) of the module docstring: Welch (1967) segments, the H1 estimator and coherence of
    Bendat & Piersol (2010, eqs. 9.12, 9.13) and its random error (eq. 9.52), with the number of
    independent averages ``n_d = K / (1 + 2 ρ²)`` (Harris 1978).
    """
    f = np.asarray(force, dtype=float)
    x = np.asarray(displacement, dtype=float)
    if f.ndim != 1 or f.shape != x.shape:
        raise InputDataError(f"force and displacement must be 1-D of one length, got shapes "
                             f"{f.shape} and {x.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(x))):
        raise InputDataError("force and displacement must be finite (no NaN or inf)")
    dt = float(sample_period)
    if not math.isfinite(dt) or dt <= 0:
        raise ConfigurationError(f"sample_period must be finite and positive, got "
                                 f"{sample_period!r}")
    length = int(segment_samples)
    if length != segment_samples or length < 8:
        raise ConfigurationError(f"segment_samples must be an integer ≥ 8, got "
                                 f"{segment_samples!r}")
    if not 0.0 <= overlap < 1.0:
        raise ConfigurationError(f"overlap must be in [0, 1), got {overlap!r}")
    step = max(1, int(round(length * (1.0 - overlap))))
    count = (f.size - length) // step + 1 if f.size >= length else 0
    if count < 2:
        raise InputDataError(f"{f.size} samples give {count} segment(s) of {length}; H1 needs "
                             "at least 2 (use more data or shorter segments)")
    window = _hann(length)
    scale = 2.0 / window.sum()
    bins = np.arange(1, length // 2)
    fk = np.fft.rfft(_segments(f, length, step) * window, axis=1)[:, bins] * scale
    xk = np.fft.rfft(_segments(x, length, step) * window, axis=1)[:, bins] * scale
    s_ff = np.sum(np.abs(fk) ** 2, axis=0)
    s_xx = np.sum(np.abs(xk) ** 2, axis=0)
    s_xf = np.sum(xk * np.conj(fk), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(s_ff > 0, s_xf / s_ff, 0.0)
        coherence = np.where(s_ff * s_xx > 0, np.abs(s_xf) ** 2 / (s_ff * s_xx), 0.0)
    coherence = np.clip(coherence, 0.0, 1.0)
    residual = np.sum(np.abs(xk - g[None, :] * fk) ** 2, axis=0) / (count - 1)
    rho = HANN_OVERLAP_CORRELATION if step < length else 0.0
    independent = count / (1.0 + 2.0 * rho**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        error = np.sqrt((1.0 - coherence) / (2.0 * independent * coherence))
    error = np.where(coherence > 0, error, np.inf)
    frequencies = 2.0 * math.pi * bins / (length * dt)
    g = g / hold_response(frequencies, dt, hold)
    frf = FrequencyResponse(frequencies, g.astype(complex), error, error.copy(), coherence,
                            int(count), residual)
    return BroadbandEstimate(frf, s_ff / count)


@dataclass(frozen=True)
class LineSelection:
    """The lines of a broadband estimate that are fit to, and why the others are not.

    Attributes
    ----------
    mask
        Per line of the estimate: kept.
    low, high
        Band of the kept lines (rad/s, NaN when none).
    failed_coherence, failed_level, outside_band, thinned
        How many lines each rule removed (in that order of application).
    """

    mask: npt.NDArray[np.bool_]
    low: float
    high: float
    failed_coherence: int
    failed_level: int
    outside_band: int
    thinned: int

    @property
    def count(self) -> int:
        """Number of kept lines."""
        return int(self.mask.sum())


def select_lines(estimate: BroadbandEstimate, min_coherence: float = 0.9, max_drop_db: float = 20.0,
                 band: tuple[float, float] | None = None,
                 lines_per_decade: int | None = 10) -> LineSelection:
    """Lines fit to: coherence and excitation-level thresholds, band, log thinning.

    Parameters
    ----------
    estimate
        The Welch estimate.
    min_coherence
        Lowest coherence ``γ²`` kept, in [0, 1].
    max_drop_db
        How far (dB, ≥ 0) a line's ``S_FF`` may lie below the median of the coherent lines.
    band
        ``(low, high)`` in rad/s; ``low`` 0 or ``high`` ∞ leaves that side open; None: all.
    lines_per_decade
        Thinning keeps, of the lines that pass, the one nearest (in log ω) to each of this many
        log-spaced targets per decade; None keeps all.

    Returns
    -------
    LineSelection

    Raises
    ------
    ConfigurationError
        A threshold out of range, a band not ``0 ≤ low < high``, or ``lines_per_decade < 1``.

    Notes
    -----
    The rules and their reasons are in the module docstring ("Which lines are fit").
    """
    if not 0.0 <= min_coherence <= 1.0:
        raise ConfigurationError(f"min_coherence must be in [0, 1], got {min_coherence!r}")
    if not max_drop_db >= 0:
        raise ConfigurationError(f"max_drop_db must be ≥ 0, got {max_drop_db!r}")
    w = estimate.frf.frequencies
    keep = estimate.frf.coherence >= min_coherence
    failed_coherence = int(w.size - keep.sum())
    level_ok = np.zeros_like(keep)
    if keep.any():
        floor = np.median(estimate.force_power[keep]) * 10.0 ** (-max_drop_db / 10.0)
        level_ok = estimate.force_power >= floor
    failed_level = int((keep & ~level_ok).sum())
    keep &= level_ok
    outside = 0
    if band is not None:
        low, high = float(band[0]), float(band[1])
        if not 0 <= low < high:
            raise ConfigurationError(f"band must be 0 ≤ low < high, got {band!r}")
        inside = (w >= low) & (w <= high)
        outside = int((keep & ~inside).sum())
        keep &= inside
    thinned = 0
    if lines_per_decade is not None and keep.sum() > 1:
        if int(lines_per_decade) < 1:
            raise ConfigurationError(f"lines_per_decade must be ≥ 1, got {lines_per_decade!r}")
        idx = np.flatnonzero(keep)
        logw = np.log10(w[idx])
        n_targets = max(2, int(math.ceil((logw[-1] - logw[0]) * lines_per_decade)) + 1)
        targets = np.linspace(logw[0], logw[-1], n_targets)
        chosen = np.unique(idx[np.abs(logw[None, :] - targets[:, None]).argmin(axis=1)])
        thinned = int(idx.size - chosen.size)
        keep = np.zeros_like(keep)
        keep[chosen] = True
    kept = w[keep]
    return LineSelection(keep, float(kept[0]) if kept.size else math.nan,
                         float(kept[-1]) if kept.size else math.nan,
                         failed_coherence, failed_level, outside, thinned)


@dataclass(frozen=True, eq=False)
class BroadbandWindow:
    """One window of a stream, its estimate and the lines kept.

    Attributes
    ----------
    start_index, end_index
        The window's samples ``[start_index, end_index)``.
    estimate
        Its Welch estimate.
    selection
        The lines kept.
    """

    start_index: int
    end_index: int
    estimate: BroadbandEstimate
    selection: LineSelection

    @property
    def response(self) -> FrequencyResponse:
        """The estimate restricted to the kept lines (what is fitted)."""
        return self.estimate.frf.at_lines(self.selection.mask)


class StreamingWelchFRF:
    """Broadband FRF of a block stream: a Welch H1 estimate of every window.

    The windows are ``window`` samples long and end on a multiple of ``hop`` (sample indices, so a
    replay gives the same windows: :class:`~.sliding.SlidingWindows`).  A block that does not
    continue the previous one (a gap or an overlap) restarts the accumulation at that block: no
    window spans a gap.

    Parameters
    ----------
    sample_period
        ``Δt`` (s).
    window
        Window length (samples).
    segment
        Welch segment length (samples), ``8 ≤ segment ≤ window``.
    hop
        Spacing of the window ends (samples), ≥ 1.
    overlap
        Overlap of the segments (:func:`estimate_welch_frf`).
    hold
        The hold divided out (:func:`estimate_welch_frf`).
    **selection
        :func:`select_lines` keyword arguments.

    Raises
    ------
    ConfigurationError
        Sizes that are not integers or out of range, a window of fewer than 2 segments, or
        settings :func:`estimate_welch_frf` or :func:`select_lines` refuses.
    """

    def __init__(self, sample_period: float, window: int, segment: int, hop: int,
                 overlap: float = 0.5, hold: Hold = None, **selection) -> None:
        if int(window) != window or int(segment) != segment or int(hop) != hop:
            raise ConfigurationError("window, segment and hop must be integers (samples)")
        if not (8 <= segment <= window and 1 <= hop):
            raise ConfigurationError(f"need 8 ≤ segment ≤ window and hop ≥ 1, got segment "
                                     f"{segment}, window {window}, hop {hop}")
        step = max(1, int(round(segment * (1.0 - overlap))))
        if (window - segment) // step + 1 < 2:
            raise ConfigurationError(f"a window of {window} samples holds fewer than 2 segments "
                                     f"of {segment}: lengthen the window")
        self.sample_period = float(sample_period)
        self.window, self.segment, self.hop = int(window), int(segment), int(hop)
        self.overlap, self.hold, self.selection = float(overlap), hold, selection
        select_lines(estimate_welch_frf(np.zeros(window), np.zeros(window), sample_period,
                                        segment, overlap), **selection)  # check the settings
        self._windows = SlidingWindows(self.window, self.hop)

    @property
    def next_index(self) -> int | None:
        """Index the next block must start at to continue the stream (None before the first)."""
        return self._windows.next_index

    @property
    def restarts(self) -> int:
        """Blocks that did not continue the stream (the accumulation restarted there)."""
        return self._windows.discontinuities

    def reset(self) -> None:
        """Forget the accumulated samples (the next block starts a new stream)."""
        self._windows.reset()

    def push(self, force: npt.ArrayLike, displacement: npt.ArrayLike,
             first_index: int) -> list[BroadbandWindow]:
        """Add a block; the windows it completes, oldest first.

        Parameters
        ----------
        force, displacement
            The block's samples.
        first_index
            Sample index of the block's first sample.

        Returns
        -------
        list of BroadbandWindow

        Raises
        ------
        InputDataError
            Samples not 1-D of one length, or non-finite.
        """
        out = []
        for start, f, x in self._windows.push(force, displacement, first_index):
            est = estimate_welch_frf(f, x, self.sample_period, self.segment, self.overlap,
                                     self.hold)
            out.append(BroadbandWindow(start, start + self.window, est,
                                       select_lines(est, **self.selection)))
        return out
