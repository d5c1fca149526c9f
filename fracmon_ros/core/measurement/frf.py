"""Frequency-response estimation from sampled force and displacement.

Notation: one *period* (window) of ``N`` samples starting at plan index ``s`` gives the line
spectrum of a signal ``y`` at harmonic ``h``,

    Y(h) = (2/N) Σ_{n=s}^{s+N−1} y_n e^{−j 2π h n / N},                                   (1)

with the phase referred to plan index 0, so for a periodic steady-state signal
``y(t) = Σ_h Re(Y_h e^{jω_h t})`` every period gives the same ``Y(h)`` and (1) is exact (no
leakage).  With ``P`` periods ``F_p``, ``X_p`` at an excited line the **H1 estimator** is

    Ĝ = Σ_p X_p F_p* / Σ_p |F_p|²                                                          (2)

(Bendat & Piersol, *Random Data*, 4th ed. 2010, §9.1; Pintelon & Schoukens, *System
Identification*, 2nd ed. 2012, §2.5 and ch. 7).  It is unbiased for noise on the displacement
only; noise on the force biases it low by ``1/(1 + σ_F²/|F|²)``.

**Noise per line.**  The noise variance of one period's line amplitude, ``σ_X² = E|X_p − E X_p|²``,
is estimated from

* the period-to-period scatter, ``Σ_p |X_p − Ĝ F_p|²`` with ``P − 1`` complex degrees of freedom
  (needs ``P ≥ 2``), and
* the non-excited DFT bins next to the line, ``Σ_p Σ_b |X_p(b)|²`` with ``P·B`` degrees of
  freedom (``B`` = ``noise_bins`` nearest non-excited harmonics; works from one period and
  assumes the noise spectrum is locally flat — Pintelon & Schoukens §2.6, the "non-excited
  lines" noise estimate),

pooled by default (``noise="pooled"``; or ``"scatter"`` / ``"bins"`` alone).  Then

    var Ĝ = σ_X² / Σ_p |F_p|²,   std|Ĝ|/|Ĝ| ≈ std ∠Ĝ ≈ sqrt(var Ĝ / 2) / |Ĝ|            (3)

(circular complex noise, small-noise approximation), and the coherence is reported as

    γ² = |Ĝ|² S_FF / (|Ĝ|² S_FF + σ_X²),   S_FF = Σ_p |F_p|² / P,                         (4)

the expected ordinary coherence ``|S_XF|²/(S_XX S_FF)`` for that noise level (the sample value
of the ordinary coherence is identically 1 for a single period).

**Hold.**  Samples of the force are not the force the plant sees: a zero-order hold applies
``H_ZOH(ω) = sinc(ωΔt/2) e^{−jωΔt/2}``, linear interpolation between samples (first-order /
triangle hold) ``H_FOH(ω) = sinc²(ωΔt/2)`` (``sinc x = sin x / x``).  The ratio of sampled
spectra is then ``Σ_m G(j(ω + m ω_s)) H_hold(ω + m ω_s)``, not ``G(jω)``: at ``Δt = 0.01`` s and
40 rad/s the FOH droop alone is −1.3 %.  ``hold="foh"`` / ``"zoh"`` divides the m = 0 term out,
leaving only the aliased terms: for the 7-layer tree at 40 rad/s and 100 Hz ≈ 0.01 % with the
triangle hold, but 1.6 % and 0.65° with the zero-order hold (its sinc decays slowly, so the
aliases are larger) — simulate with FOH when the estimate must match ``G(jω)``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.measurement.excitation import LogChirp, Multisine, SteppedSine

__all__ = [
    "FrequencyResponse",
    "Hold",
    "NoiseMethod",
    "StreamingMultisineFRF",
    "chirp_band_centres",
    "estimate_frf_chirp",
    "estimate_frf_stepped",
    "estimate_multisine_frf",
    "hold_response",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
Hold = Literal["none", "zoh", "foh"] | None
NoiseMethod = Literal["pooled", "scatter", "bins"]
_NOISE_METHODS = ("pooled", "scatter", "bins")
_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------- result type
@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """Measured frequency response ``G(jω) = X/F`` at a set of lines.

    Attributes
    ----------
    frequencies
        The lines (rad/s).
    response
        ``G(jω)`` (complex, displacement per force).
    magnitude_std
        Relative 1-σ uncertainty of ``|G|``.
    phase_std
        1-σ uncertainty of the phase (rad).
    coherence
        γ², 0 … 1 (module docstring, eq. 4).
    periods
        Periods, dwells or sweeps averaged.
    noise_variance
        ``σ_X²``, variance of one period's complex displacement line amplitude (displacement
        unit²).
    """

    frequencies: FloatArray
    response: ComplexArray
    magnitude_std: FloatArray
    phase_std: FloatArray
    coherence: FloatArray
    periods: int
    noise_variance: FloatArray

    @property
    def magnitude(self) -> FloatArray:
        """``|G|``."""
        return np.abs(self.response)

    @property
    def phase(self) -> FloatArray:
        """``∠G`` (rad, in (−π, π])."""
        return np.angle(self.response)

    def at_lines(self, keep: npt.ArrayLike) -> FrequencyResponse:
        """The response at the lines ``keep`` selects.

        Parameters
        ----------
        keep
            A boolean mask or indices of the lines.

        Returns
        -------
        FrequencyResponse
        """
        return FrequencyResponse(self.frequencies[keep], self.response[keep],
                                 self.magnitude_std[keep], self.phase_std[keep],
                                 self.coherence[keep], self.periods, self.noise_variance[keep])

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python description (magnitude and phase instead of complex numbers).

        Returns
        -------
        dict
        """
        return {
            "frequencies": self.frequencies.tolist(),
            "magnitude": self.magnitude.tolist(),
            "phase": self.phase.tolist(),
            "magnitude_std": self.magnitude_std.tolist(),
            "phase_std": self.phase_std.tolist(),
            "coherence": self.coherence.tolist(),
            "periods": self.periods,
            "noise_variance": self.noise_variance.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FrequencyResponse:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data
            A mapping as :meth:`to_dict` returns.

        Returns
        -------
        FrequencyResponse
        """
        mag = np.asarray(data["magnitude"], dtype=float)
        ph = np.asarray(data["phase"], dtype=float)
        return cls(np.asarray(data["frequencies"], dtype=float), mag * np.exp(1j * ph),
                   np.asarray(data["magnitude_std"], dtype=float),
                   np.asarray(data["phase_std"], dtype=float),
                   np.asarray(data["coherence"], dtype=float), int(data["periods"]),
                   np.asarray(data["noise_variance"], dtype=float))


# --------------------------------------------------------------------------- helpers
def hold_response(frequencies: npt.ArrayLike, sample_period: float,
                  hold: Hold = "foh") -> ComplexArray:
    """Frequency response of the sample-to-continuous hold (module docstring).

    Parameters
    ----------
    frequencies
        Angular frequencies (rad/s).
    sample_period
        ``Δt`` (s), > 0 (not checked for no hold).
    hold
        ``"zoh"``, ``"foh"`` (linear interpolation), ``"none"`` or None.

    Returns
    -------
    ndarray of complex
        ``"zoh"``: ``sinc(ωΔt/2) e^{−jωΔt/2}``; ``"foh"``: ``sinc²(ωΔt/2)``; none: 1.

    Raises
    ------
    ConfigurationError
        An unknown ``hold``, or ``sample_period`` not finite and positive.
    """
    w = np.asarray(frequencies, dtype=float)
    if hold is None or hold == "none":
        return np.ones(w.shape, dtype=complex)
    dt = float(sample_period)
    if not math.isfinite(dt) or dt <= 0:
        raise ConfigurationError(
            f"sample_period must be finite and positive, got {sample_period!r}")
    sinc = np.sinc(w * dt / _TWO_PI)  # numpy: sin(πx)/(πx), x = ωΔt/(2π)
    if hold == "zoh":
        return sinc * np.exp(-0.5j * w * dt)
    if hold == "foh":
        return (sinc**2).astype(complex)
    raise ConfigurationError(f"hold must be 'zoh', 'foh', 'none' or None, got {hold!r}")


def _check_pair(force: npt.ArrayLike, displacement: npt.ArrayLike) -> tuple[FloatArray,
                                                                           FloatArray]:
    f = np.asarray(force, dtype=float)
    x = np.asarray(displacement, dtype=float)
    if f.ndim != 1 or x.ndim != 1:
        raise InputDataError(f"force and displacement must be 1-D, got shapes {f.shape} and "
                             f"{x.shape}")
    if f.shape != x.shape:
        raise InputDataError(f"force has {f.size} samples but displacement has {x.size}")
    for name, arr in (("force", f), ("displacement", x)):
        if not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise InputDataError(f"{name} has a non-finite value at sample {bad}")
    return f, x


def _check_index(value: Any, name: str) -> int:
    try:
        ok = not isinstance(value, bool) and int(value) == value
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigurationError(f"{name} must be a whole number (sample index), got {value!r}")
    return int(value)


def _check_discard(discard: Any, samples_per_period: int) -> int:
    try:
        d = float(discard)
    except (TypeError, ValueError):
        raise ConfigurationError(f"discard must be a number of periods, got {discard!r}") from None
    if not math.isfinite(d) or d < 0:
        raise ConfigurationError(f"discard must be a finite number of periods ≥ 0, got {discard!r}")
    return int(round(d * samples_per_period))


def _check_noise(noise: str) -> str:
    if noise not in _NOISE_METHODS:
        raise ConfigurationError(f"noise must be one of {_NOISE_METHODS}, got {noise!r}")
    return noise


def _absolute_spectrum(y: FloatArray, start_index: int) -> ComplexArray:
    """(1) for one window of ``N = y.size`` samples starting at plan index ``start_index``."""
    n = y.size
    return np.fft.rfft(np.roll(y, start_index % n)) * (2.0 / n)


def _first_window(start_index: int, offset: int, n: int) -> int:
    """Index of the first window ``offset + p·n`` (p ≥ 0) that starts at or after start_index."""
    p = max(0, -(-(start_index - offset) // n))
    return offset + p * n


def _noise_bins(harmonics: npt.NDArray[np.int64], samples_per_period: int,
                count: int) -> npt.NDArray[np.int64]:
    """For each line, the ``count`` nearest harmonics that are not excited (1 ≤ b < N/2)."""
    top = (samples_per_period - 1) // 2
    free = np.setdiff1d(np.arange(1, top + 1, dtype=np.int64), harmonics)
    count = min(count, free.size)
    out = np.empty((harmonics.size, count), dtype=np.int64)
    for i, h in enumerate(harmonics):
        right = int(np.searchsorted(free, h))
        left = right - 1
        picked: list[int] = []
        while len(picked) < count:
            take_left = left >= 0 and (right >= free.size or h - free[left] <= free[right] - h)
            if take_left:
                picked.append(int(free[left]))
                left -= 1
            else:
                picked.append(int(free[right]))
                right += 1
        out[i] = picked
    return out


@dataclass(frozen=True)
class _PeriodLines:
    """Line spectra of one period: force and displacement at the lines, noise-bin power."""

    force: ComplexArray
    displacement: ComplexArray
    bin_power: FloatArray  # Σ_b |X(b)|² over the line's noise bins


def _period_lines(f: FloatArray, x: FloatArray, start_index: int,
                  harmonics: npt.NDArray[np.int64], bins: npt.NDArray[np.int64]) -> _PeriodLines:
    fs = _absolute_spectrum(f, start_index)
    xs = _absolute_spectrum(x, start_index)
    power = np.sum(np.abs(xs[bins]) ** 2, axis=1) if bins.size else np.zeros(harmonics.size)
    return _PeriodLines(fs[harmonics], xs[harmonics], power)


def _finish(frequencies: FloatArray, g: ComplexArray, var_g: FloatArray, s_ff: FloatArray,
            periods: int, noise_var: FloatArray, hold_resp: ComplexArray) -> FrequencyResponse:
    """Hold correction, (3) and (4)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.sqrt(var_g / 2.0) / np.abs(g)
        coherent = np.abs(g) ** 2 * s_ff / periods
        coherence = coherent / (coherent + noise_var)
    return FrequencyResponse(
        frequencies=np.asarray(frequencies, dtype=float).copy(),
        response=g / hold_resp,
        magnitude_std=rel,
        phase_std=rel.copy(),
        coherence=coherence,
        periods=int(periods),
        noise_variance=noise_var,
    )


def _combine(frequencies: FloatArray, lines: Sequence[_PeriodLines], bins_per_line: int,
             noise: str, hold_resp: ComplexArray) -> FrequencyResponse:
    """H1 (2) over the periods, noise variance per line, (3), (4)."""
    f = np.stack([p.force for p in lines])
    x = np.stack([p.displacement for p in lines])
    periods = f.shape[0]
    s_ff = np.sum(np.abs(f) ** 2, axis=0)
    g = np.sum(x * np.conj(f), axis=0) / s_ff
    ss_scatter = np.sum(np.abs(x - g * f) ** 2, axis=0)
    dof_scatter = periods - 1
    ss_bins = np.sum(np.stack([p.bin_power for p in lines]), axis=0)
    dof_bins = periods * bins_per_line
    if noise == "pooled":
        ss, dof = ss_scatter + ss_bins, dof_scatter + dof_bins
    elif noise == "scatter":
        ss, dof = ss_scatter, dof_scatter
    else:
        ss, dof = ss_bins, dof_bins
    noise_var = ss / dof if dof > 0 else np.full(g.shape, np.nan)
    return _finish(frequencies, g, noise_var / s_ff, s_ff, periods, noise_var, hold_resp)


# --------------------------------------------------------------------------- multisine, batch
def estimate_multisine_frf(
    force: npt.ArrayLike,
    displacement: npt.ArrayLike,
    plan: Multisine,
    start_index: int = 0,
    discard: float = 0.5,
    hold: Hold = None,
    noise: NoiseMethod = "pooled",
    noise_bins: int = 4,
) -> FrequencyResponse:
    """H1 estimate at the lines of a multisine, averaged over every whole period in the data.

    Parameters
    ----------
    force, displacement:
        Equal-length sample arrays; ``force[0]`` has plan index ``start_index`` (the excitation
        began at plan index 0).
    plan:
        The multisine.
    start_index:
        Plan index of the first sample.
    discard:
        Transient to skip, in periods from the plan start: the windows are the plan-index
        ranges ``[D + pN, D + (p+1)N)``, ``D = round(discard·N)``, ``p = 0, 1, …``; every such
        window lying wholly inside the data is used.  (Windows need not start at a multiple of
        ``N``: for a periodic signal any ``N`` consecutive samples give the exact line spectrum.)
    hold:
        ``"foh"`` / ``"zoh"`` corrects for the hold that turned the force samples into the
        applied force (module docstring); ``None`` reports the ratio of sampled spectra.
    noise, noise_bins:
        How the per-line noise variance is estimated (module docstring) and how many nearest
        non-excited harmonics per line serve as noise bins.

    Returns
    -------
    FrequencyResponse
        H1 (2) at the plan's lines, with the noise (3) and coherence (4) of the module
        docstring.

    Raises
    ------
    ConfigurationError
        ``plan`` not a Multisine, or a setting out of range.
    InputDataError
        Bad samples, or no whole window fits in the data.
    """
    if not isinstance(plan, Multisine):
        raise ConfigurationError(f"plan must be a Multisine, got {type(plan).__name__}")
    f, x = _check_pair(force, displacement)
    start = _check_index(start_index, "start_index")
    n = plan.samples_per_period
    offset = _check_discard(discard, n)
    noise = _check_noise(noise)
    nb = _check_index(noise_bins, "noise_bins")
    if nb < 0:
        raise ConfigurationError(f"noise_bins must be ≥ 0, got {noise_bins!r}")
    bins = _noise_bins(plan.harmonics, n, nb)
    first = _first_window(start, offset, n)
    stop = start + f.size
    windows = range(first, stop - n + 1, n)
    if len(windows) == 0:
        raise InputDataError(f"data covers plan samples {start}…{stop - 1}: no whole period of {n} "
                             f"samples starts at or after {first} (discard = {discard} periods); "
                             f"need at least {first + n - start} samples")
    lines = [_period_lines(f[w - start:w - start + n], x[w - start:w - start + n], w,
                           plan.harmonics, bins) for w in windows]
    return _combine(plan.frequencies, lines, bins.shape[1], noise,
                    hold_response(plan.frequencies, plan.sample_period, hold))


# --------------------------------------------------------------------------- multisine, streaming
class StreamingMultisineFRF:
    """Incremental multisine FRF: push sample blocks, get an estimate per completed period.

    Windows are those of :func:`estimate_multisine_frf` (plan indices ``[D + pN, D + (p+1)N)``,
    ``D = round(discard_periods·N)``).  Each completed window's line spectra are kept (at most
    ``window_periods`` of them) and every completion returns the H1 estimate over the last
    ``window_periods`` windows — a sliding window; it equals the batch estimate on those windows.
    Only the current window's samples are buffered.  Blocks must be contiguous: a block whose
    ``first_index`` is not the sample after the previous block raises InputDataError and leaves the
    state unchanged; :meth:`reset` resynchronises (the partial window is dropped; accumulation
    resumes at the next whole window).

    Parameters
    ----------
    plan
        The multisine.
    discard_periods
        Transient to skip, in periods from the plan start.
    window_periods
        Periods in the sliding window, ≥ 1.
    hold, noise, noise_bins
        As in :func:`estimate_multisine_frf`.

    Raises
    ------
    ConfigurationError
        ``plan`` not a Multisine, or a setting out of range.
    """

    def __init__(self, plan: Multisine, discard_periods: float = 0.5, window_periods: int = 1,
                 hold: Hold = None, noise: NoiseMethod = "pooled", noise_bins: int = 4) -> None:
        if not isinstance(plan, Multisine):
            raise ConfigurationError(f"plan must be a Multisine, got {type(plan).__name__}")
        wp = _check_index(window_periods, "window_periods")
        if wp < 1:
            raise ConfigurationError(f"window_periods must be ≥ 1, got {window_periods!r}")
        nb = _check_index(noise_bins, "noise_bins")
        if nb < 0:
            raise ConfigurationError(f"noise_bins must be ≥ 0, got {noise_bins!r}")
        self.plan = plan
        self.window_periods = wp
        self.noise = _check_noise(noise)
        self._n = plan.samples_per_period
        self._offset = _check_discard(discard_periods, self._n)
        self._hold = hold_response(plan.frequencies, plan.sample_period, hold)
        self._bins = _noise_bins(plan.harmonics, self._n, nb)
        self._f = np.empty(self._n)
        self._x = np.empty(self._n)
        self._history: deque[_PeriodLines] = deque(maxlen=wp)
        self._next: int | None = None
        self._window: int | None = None
        self._fill = 0
        self.periods_completed = 0
        self.latest: FrequencyResponse | None = None

    @property
    def next_index(self) -> int | None:
        """Plan index the next block must start at (None before the first block or after reset)."""
        return self._next

    @property
    def periods_in_window(self) -> int:
        """Completed periods currently averaged (≤ ``window_periods``)."""
        return len(self._history)

    def reset(self, first_index: int | None = None, clear_history: bool = False) -> None:
        """Drop the partial period; the next block must start at ``first_index``.

        Parameters
        ----------
        first_index
            Plan index of the next block; None: any.
        clear_history
            Also drop the completed periods of the sliding window (kept otherwise).

        Raises
        ------
        ConfigurationError
            ``first_index`` not an integer.
        """
        self._next = None if first_index is None else _check_index(first_index, "first_index")
        self._window = None
        self._fill = 0
        if clear_history:
            self._history.clear()
            self.latest = None

    def push(self, force_block: npt.ArrayLike, displacement_block: npt.ArrayLike,
             first_index: int) -> list[FrequencyResponse]:
        """Add a block whose first sample has plan index ``first_index``.

        Parameters
        ----------
        force_block, displacement_block
            The block's samples (1-D, one length, finite).
        first_index
            Plan index of the block's first sample.

        Returns
        -------
        list of FrequencyResponse
            One estimate per window completed by this block (usually zero or one).

        Raises
        ------
        InputDataError
            Bad samples, or a block that does not continue the previous one (the state is
            unchanged).
        """
        f, x = _check_pair(force_block, displacement_block)
        start = _check_index(first_index, "first_index")
        if self._next is not None and start != self._next:
            kind = "gap" if start > self._next else "overlap"
            raise InputDataError(f"block first_index = {start} is not contiguous ({kind}: expected "
                                 f"{self._next}); call reset(first_index) to resynchronise")
        if self._window is None:
            self._window = _first_window(start, self._offset, self._n)
            self._fill = 0
        out: list[FrequencyResponse] = []
        stop = start + f.size
        pos = start
        while pos < stop:
            want = self._window + self._fill  # next plan index the buffer needs
            if pos < want:  # before the window (transient or resync): skip
                pos = min(want, stop)
                continue
            take = min(stop - pos, self._n - self._fill)
            i = pos - start
            self._f[self._fill:self._fill + take] = f[i:i + take]
            self._x[self._fill:self._fill + take] = x[i:i + take]
            self._fill += take
            pos += take
            if self._fill == self._n:
                self._history.append(_period_lines(self._f, self._x, self._window,
                                                   self.plan.harmonics, self._bins))
                self.periods_completed += 1
                self._window += self._n
                self._fill = 0
                self.latest = _combine(self.plan.frequencies, list(self._history),
                                       self._bins.shape[1], self.noise, self._hold)
                out.append(self.latest)
        self._next = stop
        return out


# --------------------------------------------------------------------------- stepped sine
def estimate_frf_stepped(
    force: npt.ArrayLike,
    displacement: npt.ArrayLike,
    plan: SteppedSine,
    start_index: int = 0,
    hold: Hold = None,
) -> FrequencyResponse:
    """H1 estimate of a stepped sine from every complete measured dwell in the data.

    Parameters
    ----------
    force, displacement
        Equal-length 1-D sample arrays; ``force[0]`` has plan index ``start_index``.
    plan
        The stepped sine.
    start_index
        Plan index of the first sample (sweeps repeat from plan index 0).
    hold
        As in :func:`estimate_multisine_frf`.

    Returns
    -------
    FrequencyResponse
        ``periods`` is the number of sweeps averaged (the smallest count over the lines).

    Raises
    ------
    ConfigurationError
        ``plan`` not a SteppedSine, or a bad ``start_index`` or ``hold``.
    InputDataError
        Bad samples, or some line has no complete dwell in the data.

    Notes
    -----
    Each dwell of line ``k`` (plan indices from :meth:`SteppedSine.dwell_range`) is fitted by least
    squares with the regressors ``cos ω_k τ, −sin ω_k τ, 1`` (three-parameter sine fit, IEEE Std
    1057), ``τ`` the time since the line's segment began, giving the complex amplitudes
    ``F_r = A_F + jB_F`` and ``X_r`` (``y = Re(Y e^{jωτ}) + c``; exact for any dwell length).
    ``Ĝ = Σ_r X_r F_r*/Σ_r |F_r|²``; the noise variance of ``X_r`` is ``σ̂²(C_00 + C_11)`` with
    ``σ̂²`` the residual variance of the displacement fit (``n − 3`` degrees of freedom; assumes
    white noise) and ``C = (RᵀR)⁻¹``; ``var Ĝ = Σ_r v_r |F_r|² / (Σ_r |F_r|²)²``.
    """
    if not isinstance(plan, SteppedSine):
        raise ConfigurationError(f"plan must be a SteppedSine, got {type(plan).__name__}")
    f, x = _check_pair(force, displacement)
    start = _check_index(start_index, "start_index")
    stop = start + f.size
    dt = plan.sample_period
    sweep = plan.sweep_samples
    k = plan.frequencies.size
    g = np.empty(k, dtype=complex)
    var_g = np.empty(k)
    s_ff = np.empty(k)
    noise_var = np.empty(k)
    counts = np.empty(k, dtype=np.int64)
    for line in range(k):
        seg0, dw0, stop0 = (int(v) for v in plan.schedule[line])
        r_first = max(0, -(-(start - dw0) // sweep))
        sweeps = range(r_first, (stop - stop0) // sweep + 1) if stop >= stop0 else range(0)
        if len(sweeps) == 0:
            raise InputDataError(
                f"data (plan samples {start}…{stop - 1}) holds no complete dwell of "
                f"line {line} ({plan.frequencies[line]:.6g} rad/s; dwell "
                f"{dw0}…{stop0 - 1} of each {sweep}-sample sweep)")
        w = plan.frequencies[line]
        tau = (np.arange(dw0, stop0) - seg0) * dt
        reg = np.stack([np.cos(w * tau), -np.sin(w * tau), np.ones(tau.size)], axis=1)
        q, r = np.linalg.qr(reg)
        cov = np.linalg.inv(r.T @ r)
        fr = np.empty(len(sweeps), dtype=complex)
        xr = np.empty(len(sweeps), dtype=complex)
        vr = np.empty(len(sweeps))
        for i, rep in enumerate(sweeps):
            lo = rep * sweep + dw0 - start
            ys = np.stack([f[lo:lo + tau.size], x[lo:lo + tau.size]], axis=1)
            coef = np.linalg.solve(r, q.T @ ys)
            fr[i] = coef[0, 0] + 1j * coef[1, 0]
            xr[i] = coef[0, 1] + 1j * coef[1, 1]
            resid = ys[:, 1] - reg @ coef[:, 1]
            sigma2 = float(resid @ resid) / max(tau.size - 3, 1)
            vr[i] = sigma2 * (cov[0, 0] + cov[1, 1])
        sff = float(np.sum(np.abs(fr) ** 2))
        g[line] = np.sum(xr * np.conj(fr)) / sff
        var_g[line] = float(np.sum(vr * np.abs(fr) ** 2)) / sff**2
        s_ff[line] = sff / len(sweeps)
        noise_var[line] = float(np.mean(vr))
        counts[line] = len(sweeps)
    # _finish divides s_ff by periods; pass per-dwell power × 1 period.
    res = _finish(plan.frequencies, g, var_g, s_ff, 1, noise_var,
                  hold_response(plan.frequencies, dt, hold))
    return FrequencyResponse(res.frequencies, res.response, res.magnitude_std, res.phase_std,
                             res.coherence, int(counts.min()), res.noise_variance)


# --------------------------------------------------------------------------- log chirp
def _chirp_harmonics(plan: LogChirp) -> npt.NDArray[np.int64]:
    """Harmonics of ``2π/T`` inside the sweep that the period's DFT resolves (1 … N/2)."""
    harm = plan.band_harmonics()
    return harm[(harm >= 1) & (2 * harm < plan.samples_per_period)]


def chirp_band_centres(plan: LogChirp, bands: int | npt.ArrayLike) -> FloatArray:
    """The frequencies :func:`estimate_frf_chirp` reports with ``bands`` for ``plan``.

    Parameters
    ----------
    plan
        The log chirp.
    bands
        Centres per decade, or the centres themselves (rad/s).

    Returns
    -------
    ndarray
        The band centres (rad/s).

    Raises
    ------
    ConfigurationError
        No harmonic inside the sweep, or bad ``bands``.
    """
    w_h = _TWO_PI * _chirp_harmonics(plan) / plan.period
    if w_h.size == 0:
        raise ConfigurationError("the chirp has no harmonic inside its sweep")
    return _band_centres(bands, float(w_h[0]), float(w_h[-1]))


def _band_centres(bands: int | npt.ArrayLike, lo: float, hi: float) -> FloatArray:
    if np.ndim(bands) == 0:
        per_decade = _check_index(bands, "bands")
        if per_decade < 1:
            raise ConfigurationError(f"bands per decade must be ≥ 1, got {bands!r}")
        k = np.arange(math.ceil(math.log10(lo) * per_decade - 1e-9),
                      math.floor(math.log10(hi) * per_decade + 1e-9) + 1)
        centres = 10.0 ** (k / per_decade)
    else:
        centres = np.asarray(bands, dtype=float)
    if centres.ndim != 1 or centres.size == 0 or not np.all(np.isfinite(centres)) \
            or np.any(centres <= 0) or np.any(np.diff(centres) <= 0):
        raise ConfigurationError(
            "band centres must be a non-empty, strictly increasing array of positive "
            "frequencies (rad/s)")
    return centres


def estimate_frf_chirp(
    force: npt.ArrayLike,
    displacement: npt.ArrayLike,
    plan: LogChirp,
    start_index: int = 0,
    discard: float = 0.5,
    hold: Hold = None,
    bands: int | npt.ArrayLike | None = None,
    degree: int = 2,
) -> FrequencyResponse:
    """H1 estimate from a periodic log chirp, over every whole chirp period in the data.

    Parameters
    ----------
    force, displacement
        Equal-length 1-D sample arrays; ``force[0]`` has plan index ``start_index``.
    plan
        The log chirp.
    start_index
        Plan index of the first sample.
    discard
        Transient to skip, in periods (as in :func:`estimate_multisine_frf`).
    hold
        Divides each harmonic's displacement by :func:`hold_response` before fitting.
    bands
        None: H1 per harmonic; else centre frequencies (rad/s), or an integer: that many
        log-spaced centres per decade at ``10^(i/bands)`` inside the sweep.
    degree
        Degree of the local polynomial per band, ≥ 0.

    Returns
    -------
    FrequencyResponse
        Per harmonic (``bands=None``, with the scatter noise estimate: NaN uncertainty for one
        period), or per band centre.

    Raises
    ------
    ConfigurationError
        ``plan`` not a LogChirp, a setting out of range, or a band with fewer than
        ``degree + 2`` harmonics (lengthen the chirp or use fewer bands).
    InputDataError
        Bad samples, or no whole chirp period in the data.

    Notes
    -----
    Each window is transformed by (1) at every harmonic of ``2π/T`` inside the sweep, and H1 is
    (2).  With ``bands`` each band collects the harmonics between the geometric midpoints of
    neighbouring centres and fits, by least squares over all its harmonics and periods, the local
    polynomial ``X_p(h) = (Σ_{d≤degree} c_d u_h^d) F_p(h)``, ``u_h = ln(ω_h/ω_c)`` (cf. the local
    polynomial method, Pintelon et al., Automatica 46, 2010); the reported ``G(jω_c) = c_0`` is
    free of the bias of plain band averaging up to order ``degree`` (degree 1 leaves ≈ 0.3 % on a
    half-order response with 5 bands per decade, degree 2 ≈ 0.01 %).  The residual gives ``σ_X²``
    (``n − degree − 1`` complex degrees of freedom) and ``var c_0 = σ_X² [(AᴴA)⁻¹]_00``.
    """
    if not isinstance(plan, LogChirp):
        raise ConfigurationError(f"plan must be a LogChirp, got {type(plan).__name__}")
    f, x = _check_pair(force, displacement)
    start = _check_index(start_index, "start_index")
    n = plan.samples_per_period
    offset = _check_discard(discard, n)
    first = _first_window(start, offset, n)
    stop = start + f.size
    windows = range(first, stop - n + 1, n)
    if len(windows) == 0:
        raise InputDataError(
            f"data covers plan samples {start}…{stop - 1}: no whole chirp period of "
            f"{n} samples starts at or after {first} (discard = {discard} periods)")
    deg = _check_index(degree, "degree")
    if deg < 0:
        raise ConfigurationError(f"degree must be ≥ 0, got {degree!r}")
    harm = _chirp_harmonics(plan)
    w_h = _TWO_PI * harm / plan.period
    hold_h = hold_response(w_h, plan.sample_period, hold)
    fp = np.empty((len(windows), harm.size), dtype=complex)
    xp = np.empty((len(windows), harm.size), dtype=complex)
    for i, w0 in enumerate(windows):
        fp[i] = _absolute_spectrum(f[w0 - start:w0 - start + n], w0)[harm]
        xp[i] = _absolute_spectrum(x[w0 - start:w0 - start + n], w0)[harm] / hold_h
    periods = len(windows)
    ones = np.ones(harm.size, dtype=complex)
    if bands is None:
        s_ff = np.sum(np.abs(fp) ** 2, axis=0)
        g = np.sum(xp * np.conj(fp), axis=0) / s_ff
        if periods >= 2:
            noise_var = np.sum(np.abs(xp - g * fp) ** 2, axis=0) / (periods - 1)
        else:
            noise_var = np.full(harm.size, np.nan)
        return _finish(w_h, g, noise_var / s_ff, s_ff, periods, noise_var, ones)
    lo, hi = float(w_h[0]), float(w_h[-1])
    centres = _band_centres(bands, lo, hi)
    log_c = np.log(centres)
    mids = np.exp((log_c[1:] + log_c[:-1]) / 2)
    half = (log_c[1] - log_c[0]) / 2 if centres.size > 1 else math.log(1.1)
    half_end = (log_c[-1] - log_c[-2]) / 2 if centres.size > 1 else half
    edges = np.concatenate([[centres[0] * math.exp(-half)], mids,
                            [centres[-1] * math.exp(half_end)]])
    k = centres.size
    g = np.empty(k, dtype=complex)
    var_g = np.empty(k)
    s_ff = np.empty(k)
    noise_var = np.empty(k)
    for j in range(k):
        sel = (w_h >= edges[j]) & (w_h < edges[j + 1])
        count = int(np.sum(sel))
        if count < deg + 2:
            raise ConfigurationError(
                f"band centred at {centres[j]:.6g} rad/s holds {count} chirp "
                f"harmonics (need ≥ {deg + 2} for degree {deg}): lengthen the "
                "chirp period, use fewer bands, or keep the bands inside the sweep")
        u = np.log(w_h[sel] / centres[j])
        fb = fp[:, sel]
        xb = xp[:, sel]
        pw = np.abs(fb) ** 2
        powers = u[None, :] ** np.arange(deg + 1)[:, None]  # (deg+1, bins)
        a_mat = np.einsum("ah,bh,ph->ab", powers, powers, pw)
        rhs = np.einsum("ah,ph->a", powers, xb * np.conj(fb))
        coef = np.linalg.solve(a_mat, rhs)
        resid = xb - (coef @ powers) * fb
        nv = float(np.sum(np.abs(resid) ** 2)) / (resid.size - deg - 1)
        g[j] = coef[0]
        var_g[j] = nv * float(np.linalg.inv(a_mat)[0, 0])
        s_ff[j] = float(np.sum(pw)) / count
        noise_var[j] = nv
    return _finish(centres, g, var_g, s_ff, periods, noise_var, np.ones(k, dtype=complex))
