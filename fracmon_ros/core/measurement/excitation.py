"""Excitation signals for frequency-response measurement: multisine, stepped sine, log chirp.

All signals are evaluated on the sample grid ``t_n = n·dt`` by an integer sample index ``n``
counted from the start of the excitation plan (``n = 0``), so a node can publish force blocks
in sample time and any later block is reproduced bit for bit from ``(start_index, count)``.

**Multisine.**  A periodic sum of sines on harmonics of one fundamental ``ω0 = 2π/T``,

    u(t) = Σ_k a_k sin(ω_k t + φ_k),     ω_k = h_k ω0,  h_k ∈ ℕ distinct,  T = N·dt,

so one period holds exactly ``N`` samples and the one-period DFT sees every line on a bin, with
no leakage (Pintelon & Schoukens, *System Identification: A Frequency Domain Approach*, 2nd ed.
2012, ch. 5).  The lines are the harmonics nearest log-spaced target frequencies,
``h_k = round(ω_target,k · T / 2π)``; the period must be long enough that these are distinct.
The phase of line ``k`` is computed from ``(h_k · (n mod N)) mod N`` in integers, so the signal is
exactly periodic however long it runs (no floating-point drift of ``ω t``).

*Schroeder phases* (M. R. Schroeder, "Synthesis of low-peak-factor signals and binary sequences
with low autocorrelation", IEEE Trans. Inf. Theory 16, 1970, eq. 11): for a power spectrum
``p_l = a_l² / Σ a²`` on harmonics ``l``,

    φ_h = −2π Σ_{l < h} (h − l) p_l ,

which for ``K`` consecutive equal lines (``h = 1 … K``, ``p_l = 1/K``) is the familiar
``φ_k = −π k(k−1)/K``.  We apply the formula on the harmonic grid (``p_l = 0`` on harmonics that
are not excited).  For the sparse log-spaced line sets used here Schroeder's phases are only about
as good as random phases (crest factor ≈ 3.4 for the 25 reference lines, against ≈ 1.9 for 25
consecutive lines); ``crest_iterations`` refines them by the clipping algorithm of
E. van der Ouderaa, J. Schoukens and J. Renneboog, "Peak factor minimization using a
time-frequency domain swapping algorithm", IEEE Trans. Instrum. Meas. 37, 1988 (≈ 2.5–3.0).

**Stepped sine.**  One line at a time: line ``k`` plays ``a_k sin(ω_k τ)`` (``τ`` = time since its
segment began) for a settling time followed by a measurement dwell, then the next line; the sweep
repeats.

**Log chirp.**  ``u(t) = A sin θ(t)`` with exponentially rising instantaneous frequency
``θ'(t) = ω_start r^(t/T)``, ``r = ω1/ω0``, repeated with period ``T``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, InputDataError

__all__ = [
    "LogChirp",
    "Multisine",
    "SteppedSine",
    "add_measurement_noise",
    "crest_factor",
    "design_multisine",
    "nearest_harmonics",
    "plan_from_dict",
    "schroeder_phases",
    "shortest_distinct_period",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_TWO_PI = 2.0 * math.pi
_TABLE_LIMIT = 1 << 24  # cache one period of samples up to 16 Mi samples (128 MB)
_CHUNK = 1 << 16


# --------------------------------------------------------------------------- validation helpers
def _positive_float(value: Any, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ConfigurationError(f"{name} must be finite and positive, got {value!r}")
    return v


def _float_vector(value: Any, name: str) -> FloatArray:
    arr = np.array(value, dtype=float, copy=True)
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigurationError(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name} must be finite, got {arr}")
    return arr


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _index(value: Any, name: str) -> int:
    try:
        ok = not isinstance(value, bool) and int(value) == value
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ConfigurationError(f"{name} must be a whole number, got {value!r}")
    return int(value)


def _check_plan_dict(data: Mapping[str, Any], kind: str, keys: Sequence[str],
                     label: str) -> None:
    """InputDataError unless ``data`` is a ``kind`` plan (or names no kind) with all ``keys``."""
    found = data.get("kind", kind)
    if found != kind:
        raise InputDataError(f"plan kind is {found!r}, expected {kind!r}")
    missing = [k for k in keys if k not in data]
    if missing:
        raise InputDataError(f"{label} plan lacks {', '.join(missing)}")


def _count(value: Any) -> int:
    c = _index(value, "count")
    if c < 0:
        raise ConfigurationError(f"count must be ≥ 0, got {value!r}")
    return c


def _sample_indices(start_index: Any, count: Any, modulus: int) -> IntArray:
    """``(start_index + arange(count)) mod modulus`` in exact integer arithmetic."""
    start = _index(start_index, "start_index")
    c = _count(count)
    return (np.arange(c, dtype=np.int64) + (start % modulus)) % modulus


# --------------------------------------------------------------------------- multisine helpers
def nearest_harmonics(targets: npt.ArrayLike, period: float) -> IntArray:
    """Harmonic numbers ``h = round(ω · period / 2π)`` nearest the target frequencies.

    Parameters
    ----------
    targets
        Frequencies (rad/s).
    period
        The period ``T`` (s), > 0.

    Returns
    -------
    ndarray of int

    Raises
    ------
    ConfigurationError
        Targets not a finite vector, or ``period`` not positive.
    """
    w = _float_vector(targets, "targets")
    return np.rint(w * _positive_float(period, "period") / _TWO_PI).astype(np.int64)


def _distinct(targets: FloatArray, period: float) -> bool:
    h = np.rint(targets * period / _TWO_PI)
    return bool(h.min() >= 1 and np.unique(h).size == h.size)


def _check_targets(targets: npt.ArrayLike) -> FloatArray:
    w = _float_vector(targets, "targets")
    if np.any(w <= 0):
        raise ConfigurationError(f"targets must be positive frequencies (rad/s), got {w}")
    if np.any(np.diff(w) <= 0):
        raise ConfigurationError("targets must be strictly increasing (rad/s)")
    return w


def shortest_distinct_period(
    targets: npt.ArrayLike,
    sample_period: float | None = None,
    min_period: float | None = None,
) -> float:
    """Shortest period whose nearest harmonics of ``2π/period`` are distinct and ≥ 1.

    Parameters
    ----------
    targets
        Line frequencies (rad/s), strictly increasing.
    sample_period
        ``dt`` (s); None: the infimum over all real periods.
    min_period
        Search only periods ≥ this (s).

    Returns
    -------
    float
        Without ``sample_period`` the infimum ``T*`` of the admissible periods (a breakpoint; every
        period slightly above it qualifies); with it, the shortest whole number of samples
        ``N·dt`` that qualifies.  For the 25 targets ``10^−0.8 … 10^1.6`` rad/s this is ≈ 89.4 s.

    Raises
    ------
    ConfigurationError
        Targets not positive and strictly increasing, or a period not positive.

    Notes
    -----
    ``h_i(T) = round(ω_i T / 2π)`` is piecewise constant in ``T`` and changes only at the
    breakpoints ``T = 2π (m + ½)/ω_i``, so the periods that work form a union of intervals between
    breakpoints; the search walks the breakpoints in order up to ``2π / min Δω`` (beyond which
    targets are at least one harmonic apart and always distinct) and tests each interval.
    """
    w = _check_targets(targets)
    dt = None if sample_period is None else _positive_float(sample_period, "sample_period")
    lower = 0.0 if min_period is None else _positive_float(min_period, "min_period")
    # h ≥ 1 for the lowest target needs T > π/ω_min; beyond 2π/min Δω all lines are distinct.
    lower = max(lower, math.pi / w[0])
    upper = max(_TWO_PI / np.min(np.diff(w)) if w.size > 1 else lower, lower)
    lo = lower
    while True:
        # Breakpoints in [lo, hi], searched in windows of doubling length to bound memory.
        hi = min(2.0 * lo, upper) if lo < upper else np.inf
        span_hi = hi if np.isfinite(hi) else lo
        m_lo = np.ceil(w * lo / _TWO_PI - 0.5)
        m_hi = np.floor(w * span_hi / _TWO_PI - 0.5)
        pts = [np.array([lo])]
        for wi, a, b in zip(w, m_lo, m_hi, strict=True):
            if b >= a:
                pts.append(_TWO_PI * (np.arange(a, b + 1) + 0.5) / wi)
        bps = np.unique(np.concatenate(pts))
        bps = bps[(bps >= lo) & (bps < hi)]
        bps = np.append(bps, hi)
        left, right = bps[:-1], bps[1:]
        mids = np.where(np.isfinite(right), left + (right - left) / 2, left * (1 + 1e-9) + 1.0)
        for c0 in range(0, mids.size, 4096):  # vectorised test of the interval midpoints
            h = np.rint(w[None, :] * mids[c0:c0 + 4096, None] / _TWO_PI)
            ok = (h[:, 0] >= 1) & np.all(np.diff(h, axis=1) > 0, axis=1)
            for i in c0 + np.flatnonzero(ok):
                a, b = float(left[i]), float(right[i])
                if dt is None:
                    return a
                n = max(1, math.floor(a / dt))
                while n * dt <= b:
                    if n * dt >= lower and _distinct(w, n * dt):
                        return float(n * dt)
                    n += 1
        lo = hi


def schroeder_phases(harmonics: npt.ArrayLike, amplitudes: npt.ArrayLike) -> FloatArray:
    """Schroeder (1970) phases on the harmonic grid, wrapped to [−π, π).

    Parameters
    ----------
    harmonics
        Harmonic numbers of the lines (1-D).
    amplitudes
        Their amplitudes (same length).

    Returns
    -------
    ndarray
        ``φ_h`` per line (rad).

    Raises
    ------
    InputDataError
        Arrays not 1-D of one length.

    Notes
    -----
    ``φ_h = −2π Σ_{l<h} (h − l) p_l`` with ``p_l = a_l²/Σ a²`` (Schroeder, IEEE Trans. Inf.
    Theory 16, 1970, eq. 11); for consecutive harmonics ``1 … K`` with equal amplitudes this is
    ``φ_k = −π k(k−1)/K``.
    """
    h = np.asarray(harmonics, dtype=np.int64)
    a = np.asarray(amplitudes, dtype=float)
    if h.shape != a.shape or h.ndim != 1:
        raise InputDataError("harmonics and amplitudes must be 1-D arrays of equal length")
    p = a**2 / np.sum(a**2)
    # Σ_{l<h}(h − l)p_l evaluated exactly in the harmonic offsets, then reduced mod 1 cycle.
    lower = h[None, :] < h[:, None]
    cycles = np.sum(np.where(lower, (h[:, None] - h[None, :]) * p[None, :], 0.0), axis=1)
    phi = -_TWO_PI * np.mod(cycles, 1.0)
    return np.mod(phi + math.pi, _TWO_PI) - math.pi


def crest_factor(x: npt.ArrayLike) -> float:
    """Peak over RMS, ``max|x| / sqrt(mean x²)``.

    Parameters
    ----------
    x
        The signal.

    Returns
    -------
    float

    Raises
    ------
    InputDataError
        An all-zero signal.
    """
    arr = np.asarray(x, dtype=float)
    rms = math.sqrt(float(np.mean(arr**2)))
    if rms == 0:
        raise InputDataError("crest factor of an all-zero signal is undefined")
    return float(np.max(np.abs(arr)) / rms)


def _one_period(harmonics: IntArray, amplitudes: FloatArray, phases: FloatArray,
                n: IntArray, samples_per_period: int) -> FloatArray:
    """Σ_k a_k sin(2π (h_k n mod N)/N + φ_k) for integer ``n`` already reduced mod N."""
    out = np.zeros(n.shape, dtype=float)
    scale = _TWO_PI / samples_per_period
    for hk, ak, pk in zip(harmonics, amplitudes, phases, strict=True):
        m = (int(hk) * n) % samples_per_period
        out += ak * np.sin(m * scale + pk)
    return out


def _clip_refine(harmonics: IntArray, amplitudes: FloatArray, phases: FloatArray,
                 samples_per_period: int, iterations: int, level: float = 0.8) -> FloatArray:
    """Van der Ouderaa et al. (1988) peak-factor reduction: clip, keep the line phases, repeat."""
    n_fft = samples_per_period
    spectrum = np.zeros(n_fft // 2 + 1, dtype=complex)

    def synth(ph: FloatArray) -> FloatArray:
        # a sin(ωt + φ) = Re(a e^{j(φ − π/2)} e^{jωt}); irfft of X_h = N a e^{j(φ−π/2)}/2.
        spectrum[:] = 0
        spectrum[harmonics] = amplitudes * np.exp(1j * (ph - math.pi / 2)) * (n_fft / 2)
        return np.fft.irfft(spectrum, n_fft)

    best, best_cf = phases, crest_factor(synth(phases))
    ph = phases
    for _ in range(iterations):
        x = synth(ph)
        cf = crest_factor(x)
        if cf < best_cf:
            best, best_cf = ph, cf
        limit = level * float(np.max(np.abs(x)))
        ph = np.angle(np.fft.rfft(np.clip(x, -limit, limit))[harmonics]) + math.pi / 2
    x = synth(ph)
    if crest_factor(x) < best_cf:
        best = ph
    return np.mod(np.asarray(best, dtype=float) + math.pi, _TWO_PI) - math.pi


# --------------------------------------------------------------------------- Multisine
@dataclass(frozen=True, eq=False)
class Multisine:
    """A periodic multisine ``u(t) = Σ_k a_k sin(ω_k t + φ_k)`` on the harmonics ``h_k`` of 2π/T.

    Build one with :func:`design_multisine`; the constructor only checks consistency.

    Attributes
    ----------
    frequencies
        The lines (rad/s), exactly ``2π h_k / period``.
    harmonics
        ``h_k``, ≥ 1, strictly increasing, below Nyquist.
    amplitudes
        ``a_k`` in the force unit (N), ≥ 0.
    phases
        ``φ_k`` (rad).
    period
        ``T = samples_per_period · sample_period`` (s).
    sample_period
        ``dt`` (s).
    samples_per_period
        ``N``, ≥ 3.

    Raises
    ------
    ConfigurationError
        On construction: inconsistent or out-of-range fields.
    """

    frequencies: FloatArray
    harmonics: IntArray
    amplitudes: FloatArray
    phases: FloatArray
    period: float
    sample_period: float
    samples_per_period: int

    def __post_init__(self) -> None:
        dt = _positive_float(self.sample_period, "sample_period")
        n = _index(self.samples_per_period, "samples_per_period")
        if n < 3:
            raise ConfigurationError(f"samples_per_period must be ≥ 3, got {n}")
        period = _positive_float(self.period, "period")
        if abs(period - n * dt) > 1e-9 * period:
            raise ConfigurationError(
                f"period = {period} s must equal samples_per_period · sample_period "
                f"= {n} · {dt} = {n * dt} s")
        h_in = np.asarray(self.harmonics)
        if h_in.ndim != 1 or h_in.size == 0 or not np.all(np.equal(np.mod(h_in, 1), 0)):
            raise ConfigurationError(f"harmonics must be a non-empty 1-D array of whole numbers, "
                                     f"got {self.harmonics!r}")
        h = h_in.astype(np.int64)
        if np.any(np.diff(h) <= 0) or h[0] < 1:
            raise ConfigurationError(f"harmonics must be ≥ 1 and strictly increasing, got {h}")
        if 2 * h[-1] >= n:
            raise ConfigurationError(
                f"harmonic {h[-1]} ({_TWO_PI * h[-1] / period:.6g} rad/s) is at or "
                f"above Nyquist (harmonic {n / 2:g} = {math.pi / dt:.6g} rad/s)")
        w = _float_vector(self.frequencies, "frequencies")
        a = _float_vector(self.amplitudes, "amplitudes")
        ph = _float_vector(self.phases, "phases")
        for name, arr in (("frequencies", w), ("amplitudes", a), ("phases", ph)):
            if arr.shape != h.shape:
                raise ConfigurationError(
                    f"{name} has {arr.size} entries but there are {h.size} harmonics")
        exact = _TWO_PI * h / period
        if not np.allclose(w, exact, rtol=1e-9, atol=0):
            bad = int(np.argmax(np.abs(w / exact - 1)))
            raise ConfigurationError(
                f"frequencies[{bad}] = {w[bad]} rad/s is not harmonic {h[bad]} of "
                f"2π/period = {exact[bad]} rad/s")
        if np.any(a < 0):
            raise ConfigurationError("amplitudes must be non-negative")
        object.__setattr__(self, "frequencies", _readonly(exact))
        object.__setattr__(self, "harmonics", _readonly(h))
        object.__setattr__(self, "amplitudes", _readonly(a))
        object.__setattr__(self, "phases", _readonly(ph))
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "sample_period", dt)
        object.__setattr__(self, "samples_per_period", n)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Multisine):
            return NotImplemented
        return (self.period == other.period and self.sample_period == other.sample_period
                and self.samples_per_period == other.samples_per_period
                and all(np.array_equal(getattr(self, f), getattr(other, f))
                        for f in ("frequencies", "harmonics", "amplitudes", "phases")))

    __hash__ = None  # type: ignore[assignment]

    @property
    def fundamental(self) -> float:
        """``ω0 = 2π / period`` (rad/s)."""
        return _TWO_PI / self.period

    @property
    def rms(self) -> float:
        """RMS over one period, ``sqrt(Σ a_k² / 2)`` (exact for distinct sub-Nyquist lines)."""
        return math.sqrt(float(np.sum(self.amplitudes**2)) / 2)

    @property
    def line_spectrum(self) -> npt.NDArray[np.complex128]:
        """Complex line amplitudes ``U_k = a_k e^{j(φ_k − π/2)}``: ``u = Σ Re(U_k e^{jω_k t})``."""
        return self.amplitudes * np.exp(1j * (self.phases - math.pi / 2))

    @cached_property
    def _table(self) -> FloatArray | None:
        if self.samples_per_period > _TABLE_LIMIT:
            return None
        n = np.arange(self.samples_per_period, dtype=np.int64)
        table = _one_period(self.harmonics, self.amplitudes, self.phases, n,
                            self.samples_per_period)
        return _readonly(table)

    def samples(self, start_index: int, count: int) -> FloatArray:
        """Force samples ``u(n·dt)`` for ``n = start_index … start_index + count − 1``.

        Parameters
        ----------
        start_index
            Plan index of the first sample, ≥ 0.
        count
            Number of samples, ≥ 0.

        Returns
        -------
        ndarray
            ``count`` force samples.

        Raises
        ------
        ConfigurationError
            ``start_index`` or ``count`` not a whole number ≥ 0.

        Notes
        -----
        The phase of each line is ``2π ((h_k n) mod N)/N + φ_k`` with integer ``n mod N``, so
        ``samples(n, c)`` and ``samples(n + N, c)`` are bitwise equal for any ``n``.
        """
        idx = _sample_indices(start_index, count, self.samples_per_period)
        table = self._table
        if table is not None:
            return table[idx]
        out = np.empty(idx.shape, dtype=float)
        for lo in range(0, idx.size, _CHUNK):
            out[lo:lo + _CHUNK] = _one_period(self.harmonics, self.amplitudes, self.phases,
                                              idx[lo:lo + _CHUNK], self.samples_per_period)
        return out

    def crest_factor(self) -> float:
        """Crest factor (peak / RMS) of one period on the sample grid.

        Returns
        -------
        float
        """
        return crest_factor(self.samples(0, self.samples_per_period))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python (JSON-ready) description, for the excitation-plan message.

        Returns
        -------
        dict
        """
        return {
            "kind": "multisine",
            "frequencies": self.frequencies.tolist(),
            "harmonics": self.harmonics.tolist(),
            "amplitudes": self.amplitudes.tolist(),
            "phases": self.phases.tolist(),
            "period": self.period,
            "sample_period": self.sample_period,
            "samples_per_period": self.samples_per_period,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Multisine:
        """Inverse of :meth:`to_dict` (``kind``, if present, must be ``"multisine"``).

        Parameters
        ----------
        data
            A mapping as :meth:`to_dict` returns.

        Returns
        -------
        Multisine

        Raises
        ------
        InputDataError
            ``data`` names another kind or lacks a key.
        ConfigurationError
            The values make no valid plan.
        """
        _check_plan_dict(data, "multisine", ("harmonics", "amplitudes", "phases",
                                             "sample_period", "samples_per_period"), "multisine")
        n = _index(data["samples_per_period"], "samples_per_period")
        dt = _positive_float(data["sample_period"], "sample_period")
        period = float(data.get("period", n * dt))
        h = np.asarray(data["harmonics"], dtype=np.int64)
        w = data.get("frequencies", _TWO_PI * h / period)
        return cls(np.asarray(w, dtype=float), h, np.asarray(data["amplitudes"], dtype=float),
                   np.asarray(data["phases"], dtype=float), period, dt, n)


def design_multisine(
    targets: npt.ArrayLike,
    sample_period: float,
    period: float | None = None,
    amplitudes: npt.ArrayLike | str = "flat",
    gain: npt.ArrayLike | Callable[[FloatArray], npt.ArrayLike] | None = None,
    rms: float = 1.0,
    min_period: float | None = None,
    crest_iterations: int = 0,
) -> Multisine:
    """Multisine on the harmonics nearest ``targets`` (rad/s, strictly increasing).

    Parameters
    ----------
    targets:
        Wanted line frequencies (rad/s).
    sample_period:
        ``dt`` (s).
    period:
        Excitation period (s), rounded to ``N = round(period/dt)`` samples.  ``None`` picks the
        shortest whole-sample period whose nearest harmonics are distinct
        (:func:`shortest_distinct_period`, at least ``min_period``).  A longer period puts the
        lines closer to the targets (within 3 % for 154.7 s and the 25 reference targets).
    amplitudes:
        ``"flat"`` (equal), ``"inverse_gain"`` (``a_k ∝ 1/|G_k|``, flat output spectrum), or an
        array of relative amplitudes, one per target.
    gain:
        For ``"inverse_gain"``: ``|G|`` at the targets (array), or a function returning ``|G|``
        (or ``G``) at the actual line frequencies.
    rms:
        RMS of the force (``sqrt(Σ a_k²/2)``), in the force unit.
    min_period:
        Shortest period allowed (s).
    crest_iterations:
        0 keeps the Schroeder phases; > 0 refines them by that many clipping iterations
        (van der Ouderaa et al. 1988), keeping the lowest crest factor seen.

    Returns
    -------
    Multisine

    Raises
    ------
    ConfigurationError
        Targets not positive and increasing, a setting out of range, a period too short for
        the targets (two on one harmonic, or one below half the fundamental), or a gain not
        finite and positive.
    """
    w = _check_targets(targets)
    dt = _positive_float(sample_period, "sample_period")
    if period is None:
        t = shortest_distinct_period(w, dt, min_period)
        n = int(round(t / dt))
    else:
        p = _positive_float(period, "period")
        n = int(round(p / dt))
        if n < 3:
            raise ConfigurationError(f"period = {p} s is shorter than 3 samples of {dt} s")
        if min_period is not None and n * dt < _positive_float(min_period, "min_period"):
            raise ConfigurationError(f"period = {n * dt} s is below min_period = {min_period} s")
    t_per = n * dt
    h = np.rint(w * t_per / _TWO_PI).astype(np.int64)
    if h[0] < 1:
        raise ConfigurationError(
            f"target {w[0]:.6g} rad/s is below half the fundamental "
            f"{_TWO_PI / t_per:.6g} rad/s of period {t_per} s: lengthen the period")
    same = np.flatnonzero(np.diff(h) == 0)
    if same.size:
        i = int(same[0])
        raise ConfigurationError(
            f"targets {w[i]:.6g} and {w[i + 1]:.6g} rad/s both fall on harmonic "
            f"{h[i]} of period {t_per} s; lengthen the period (shortest distinct: "
            f"{shortest_distinct_period(w, dt):.6g} s)")
    if 2 * h[-1] >= n:
        raise ConfigurationError(f"target {w[-1]:.6g} rad/s lies at or above Nyquist π/dt = "
                                 f"{math.pi / dt:.6g} rad/s; shorten sample_period")
    lines = _TWO_PI * h / t_per
    if isinstance(amplitudes, str):
        if amplitudes == "flat":
            rel = np.ones(w.size)
        elif amplitudes == "inverse_gain":
            if gain is None:
                raise ConfigurationError(
                    "amplitudes='inverse_gain' needs gain (|G| at the targets, or a "
                    "function of ω)")
            g = np.abs(np.asarray(gain(lines) if callable(gain) else gain, dtype=complex))
            if g.shape != w.shape:
                raise ConfigurationError(f"gain has shape {g.shape}, expected one value per target "
                                         f"{w.shape}")
            if not np.all(np.isfinite(g)) or np.any(g <= 0):
                raise ConfigurationError("gain must be finite and positive at every target")
            rel = 1.0 / g
        else:
            raise ConfigurationError(f"amplitudes must be 'flat', 'inverse_gain' or an array, "
                                     f"got {amplitudes!r}")
    else:
        rel = _float_vector(amplitudes, "amplitudes")
        if rel.shape != w.shape:
            raise ConfigurationError(
                f"amplitudes has {rel.size} entries, expected {w.size} (one per "
                "target)")
        if np.any(rel < 0) or not np.any(rel > 0):
            raise ConfigurationError("amplitudes must be non-negative and not all zero")
    r = _positive_float(rms, "rms")
    a = rel * (r / math.sqrt(float(np.sum(rel**2)) / 2))
    phases = schroeder_phases(h, a)
    iters = _index(crest_iterations, "crest_iterations")
    if iters < 0:
        raise ConfigurationError(f"crest_iterations must be ≥ 0, got {crest_iterations!r}")
    if iters:
        phases = _clip_refine(h, a, phases, n, iters)
    return Multisine(lines, h, a, phases, t_per, dt, n)


# --------------------------------------------------------------------------- stepped sine
def _per_line(value: Any, k: int, name: str) -> FloatArray:
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(k, float(arr))
    if arr.shape != (k,):
        raise ConfigurationError(f"{name} must be one number or {k} numbers (one per line), "
                                 f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name} must be finite")
    return arr


@dataclass(frozen=True, eq=False)
class SteppedSine:
    """Stepped sine: one line at a time, ``a_k sin(ω_k τ)``, ``τ`` the time since the line began.

    Line ``k`` occupies ``settle_samples[k] + dwell_samples[k]`` samples: first ``settle_periods``
    periods of its own frequency for the transient to decay, then ``dwell_periods`` periods that
    are measured; then the next line starts at phase 0.  The sweep (all lines) repeats every
    ``sweep_samples`` samples, starting at plan index 0.

    Attributes
    ----------
    frequencies
        The lines (rad/s), positive, below Nyquist.
    amplitudes, dwell_periods, settle_periods
        Per line (or one for all): amplitude (force unit), measured and settling periods.
    sample_period
        ``dt`` (s).
    settle_samples, dwell_samples, segment_starts
        Derived: samples per settling stretch and dwell, and each line's first sample in a sweep.

    Raises
    ------
    ConfigurationError
        On construction: a field out of range, or a dwell shorter than 4 samples.

    Notes
    -----
    *Approximation*: a whole number of periods of ``ω_k`` is rarely a whole number of samples, so
    both durations are rounded to whole samples, ``round(c · 2π/(ω_k dt))``; a dwell then holds
    ``dwell_periods`` cycles to within half a sample.  The estimator
    (:func:`fracmon_ros.core.measurement.frf.estimate_frf_stepped`) fits a sine by least squares,
    which is exact for any dwell length, so the rounding costs no accuracy.
    """

    frequencies: FloatArray
    amplitudes: FloatArray
    dwell_periods: FloatArray
    settle_periods: FloatArray
    sample_period: float
    settle_samples: IntArray = field(init=False)
    dwell_samples: IntArray = field(init=False)
    segment_starts: IntArray = field(init=False)

    def __post_init__(self) -> None:
        dt = _positive_float(self.sample_period, "sample_period")
        w = _float_vector(self.frequencies, "frequencies")
        k = w.size
        if np.any(w <= 0):
            raise ConfigurationError("frequencies must be positive (rad/s)")
        if np.any(w * dt >= math.pi):
            bad = int(np.argmax(w))
            raise ConfigurationError(f"frequency {w[bad]:.6g} rad/s is at or above Nyquist π/dt = "
                                     f"{math.pi / dt:.6g} rad/s")
        a = _per_line(self.amplitudes, k, "amplitudes")
        if np.any(a < 0):
            raise ConfigurationError("amplitudes must be non-negative")
        dwell = _per_line(self.dwell_periods, k, "dwell_periods")
        settle = _per_line(self.settle_periods, k, "settle_periods")
        if np.any(dwell <= 0):
            raise ConfigurationError(f"dwell_periods must be positive, got {dwell}")
        if np.any(settle < 0):
            raise ConfigurationError(f"settle_periods must be ≥ 0, got {settle}")
        line_period = _TWO_PI / (w * dt)  # samples per cycle
        dwell_n = np.rint(dwell * line_period).astype(np.int64)
        settle_n = np.rint(settle * line_period).astype(np.int64)
        if np.any(dwell_n < 4):
            bad = int(np.argmin(dwell_n))
            raise ConfigurationError(
                f"dwell of line {bad} ({w[bad]:.6g} rad/s) is {dwell_n[bad]} samples;"
                " need ≥ 4")
        starts = np.concatenate([[0], np.cumsum(settle_n + dwell_n)]).astype(np.int64)
        for name, arr in (("frequencies", w), ("amplitudes", a), ("dwell_periods", dwell),
                          ("settle_periods", settle), ("settle_samples", settle_n),
                          ("dwell_samples", dwell_n), ("segment_starts", starts)):
            object.__setattr__(self, name, _readonly(arr))
        object.__setattr__(self, "sample_period", dt)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SteppedSine):
            return NotImplemented
        return self.sample_period == other.sample_period and all(
            np.array_equal(getattr(self, f), getattr(other, f))
            for f in ("frequencies", "amplitudes", "dwell_periods", "settle_periods"))

    __hash__ = None  # type: ignore[assignment]

    @property
    def sweep_samples(self) -> int:
        """Samples in one sweep over all lines (the repetition period of the signal)."""
        return int(self.segment_starts[-1])

    @property
    def period(self) -> float:
        """Sweep duration (s)."""
        return self.sweep_samples * self.sample_period

    @property
    def schedule(self) -> IntArray:
        """One row per line: ``[start, dwell_start, stop)`` sample indices within a sweep."""
        starts = self.segment_starts[:-1]
        return np.stack([starts, starts + self.settle_samples, self.segment_starts[1:]], axis=1)

    def dwell_range(self, line: int, sweep: int = 0) -> tuple[int, int]:
        """Plan sample indices ``[first, stop)`` of the measured dwell of ``line`` in ``sweep``.

        Parameters
        ----------
        line
            Line index.
        sweep
            Sweep number (0 is the first).

        Returns
        -------
        tuple of int
            ``(first, stop)``.
        """
        row = self.schedule[line]
        base = sweep * self.sweep_samples
        return int(base + row[1]), int(base + row[2])

    def active_line(self, start_index: int, count: int) -> IntArray:
        """Index of the line playing at each sample ``start_index … start_index + count − 1``.

        Parameters
        ----------
        start_index
            Plan index of the first sample, ≥ 0.
        count
            Number of samples, ≥ 0.

        Returns
        -------
        ndarray
            Line index per sample.

        Raises
        ------
        ConfigurationError
            ``start_index`` or ``count`` not a whole number ≥ 0.
        """
        pos = _sample_indices(start_index, count, self.sweep_samples)
        return np.searchsorted(self.segment_starts, pos, side="right").astype(np.int64) - 1

    def in_dwell(self, start_index: int, count: int) -> npt.NDArray[np.bool_]:
        """True where the sample lies in a measured dwell (not in a settling stretch).

        Parameters
        ----------
        start_index
            Plan index of the first sample, ≥ 0.
        count
            Number of samples, ≥ 0.

        Returns
        -------
        ndarray of bool

        Raises
        ------
        ConfigurationError
            ``start_index`` or ``count`` not a whole number ≥ 0.
        """
        pos = _sample_indices(start_index, count, self.sweep_samples)
        line = np.searchsorted(self.segment_starts, pos, side="right") - 1
        return pos >= self.segment_starts[line] + self.settle_samples[line]

    def samples(self, start_index: int, count: int) -> FloatArray:
        """Force samples ``a_k sin(ω_k (n − s_k) dt)`` with ``s_k`` the start of the segment.

        Parameters
        ----------
        start_index
            Plan index of the first sample, ≥ 0.
        count
            Number of samples, ≥ 0.

        Returns
        -------
        ndarray
            ``count`` force samples.

        Raises
        ------
        ConfigurationError
            ``start_index`` or ``count`` not a whole number ≥ 0.
        """
        pos = _sample_indices(start_index, count, self.sweep_samples)
        line = np.searchsorted(self.segment_starts, pos, side="right") - 1
        local = pos - self.segment_starts[line]
        return self.amplitudes[line] * np.sin(self.frequencies[line] * (local * self.sample_period))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python description, for the excitation-plan message.

        Returns
        -------
        dict
        """
        return {
            "kind": "stepped_sine",
            "frequencies": self.frequencies.tolist(),
            "amplitudes": self.amplitudes.tolist(),
            "phases": [0.0] * self.frequencies.size,
            "dwell_periods": self.dwell_periods.tolist(),
            "settle_periods": self.settle_periods.tolist(),
            "period": self.period,
            "sample_period": self.sample_period,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SteppedSine:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data
            A mapping as :meth:`to_dict` returns.

        Returns
        -------
        SteppedSine

        Raises
        ------
        InputDataError
            ``data`` names another kind or lacks a key.
        ConfigurationError
            The values make no valid plan.
        """
        _check_plan_dict(data, "stepped_sine", ("frequencies", "amplitudes", "dwell_periods",
                                                "settle_periods", "sample_period"), "stepped-sine")
        return cls(np.asarray(data["frequencies"], dtype=float),
                   np.asarray(data["amplitudes"], dtype=float),
                   np.asarray(data["dwell_periods"], dtype=float),
                   np.asarray(data["settle_periods"], dtype=float),
                   float(data["sample_period"]))


# --------------------------------------------------------------------------- log chirp
@dataclass(frozen=True, eq=False)
class LogChirp:
    """Periodic exponential (log) chirp from ``f0`` to ``f1`` (rad/s) over ``duration`` (s).

    Attributes
    ----------
    f0, f1
        Nominal start and stop frequencies (rad/s), positive, different, below Nyquist.
    duration
        The period ``T = N dt`` (s; rounded to whole samples on construction).
    amplitude
        ``A`` (force unit), ≥ 0.
    sample_period
        ``dt`` (s).
    samples_per_period, cycles
        Derived: ``N`` and ``M``.

    Raises
    ------
    ConfigurationError
        On construction: a field out of range, fewer than 4 samples or less than one cycle.

    Notes
    -----
    ``u(t) = A sin θ(t mod T)``, ``θ(t) = 2π M (r^(t/T) − 1)/(r − 1)``, ``r = f1/f0``, with
    ``T = N dt``, ``N = round(duration/dt)``.  ``M`` (cycles per period) is
    ``round(f0 T (r − 1) / (2π ln r))``, so each period closes on a whole cycle and the repeated
    signal is continuous; the instantaneous frequency ``θ'(t) = 2π M ln r r^(t/T) / (T (r − 1))``
    then runs from ``start_frequency`` to ``stop_frequency``, which differ from ``f0``, ``f1`` by
    the common factor ``1 + ε``, ``|ε| ≤ 1/(2M)``.  Its spectrum sits on the harmonics of
    ``2π/T`` (exactly periodic: the time is ``(n mod N)·dt`` in integers).
    """

    f0: float
    f1: float
    duration: float
    amplitude: float
    sample_period: float
    samples_per_period: int = field(init=False)
    cycles: int = field(init=False)

    def __post_init__(self) -> None:
        dt = _positive_float(self.sample_period, "sample_period")
        f0 = _positive_float(self.f0, "f0")
        f1 = _positive_float(self.f1, "f1")
        if f0 == f1:
            raise ConfigurationError(f"f0 and f1 must differ (both {f0} rad/s)")
        dur = _positive_float(self.duration, "duration")
        amp = float(self.amplitude)
        if not math.isfinite(amp) or amp < 0:
            raise ConfigurationError(
                f"amplitude must be finite and non-negative, got {self.amplitude!r}")
        n = int(round(dur / dt))
        if n < 4:
            raise ConfigurationError(f"duration = {dur} s is shorter than 4 samples of {dt} s")
        if max(f0, f1) * dt >= math.pi:
            raise ConfigurationError(
                f"max(f0, f1) = {max(f0, f1):.6g} rad/s is at or above Nyquist "
                f"π/dt = {math.pi / dt:.6g} rad/s")
        t = n * dt
        r = f1 / f0
        m = int(round(f0 * t * (r - 1) / (_TWO_PI * math.log(r))))
        if m < 1:
            raise ConfigurationError(f"duration = {dur} s holds less than one cycle of the sweep")
        for name, value in (("f0", f0), ("f1", f1), ("duration", t), ("amplitude", amp),
                            ("sample_period", dt), ("samples_per_period", n), ("cycles", m)):
            object.__setattr__(self, name, value)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LogChirp):
            return NotImplemented
        return (self.f0, self.f1, self.duration, self.amplitude, self.sample_period) == (
            other.f0, other.f1, other.duration, other.amplitude, other.sample_period)

    __hash__ = None  # type: ignore[assignment]

    @property
    def period(self) -> float:
        """``T = samples_per_period · sample_period`` (s)."""
        return self.duration

    @property
    def _rate(self) -> float:
        r = self.f1 / self.f0
        return _TWO_PI * self.cycles * math.log(r) / (self.period * (r - 1))

    @property
    def start_frequency(self) -> float:
        """Instantaneous frequency at ``t = 0`` (rad/s), ≈ ``f0``."""
        return self._rate

    @property
    def stop_frequency(self) -> float:
        """Instantaneous frequency at ``t → T`` (rad/s), ≈ ``f1``."""
        return self._rate * self.f1 / self.f0

    def band_harmonics(self) -> IntArray:
        """Harmonics of ``2π/T`` inside the swept band [start, stop] frequency.

        Returns
        -------
        ndarray of int
        """
        lo, hi = sorted((self.start_frequency, self.stop_frequency))
        w0 = _TWO_PI / self.period
        return np.arange(math.ceil(lo / w0), math.floor(hi / w0) + 1, dtype=np.int64)

    def samples(self, start_index: int, count: int) -> FloatArray:
        """Force samples ``A sin θ((n mod N) dt)`` for ``n = start_index … + count − 1``.

        Parameters
        ----------
        start_index
            Plan index of the first sample, ≥ 0.
        count
            Number of samples, ≥ 0.

        Returns
        -------
        ndarray
            ``count`` force samples.

        Raises
        ------
        ConfigurationError
            ``start_index`` or ``count`` not a whole number ≥ 0.
        """
        pos = _sample_indices(start_index, count, self.samples_per_period)
        r = self.f1 / self.f0
        frac = pos / self.samples_per_period
        cycles = self.cycles * np.expm1(frac * math.log(r)) / (r - 1)
        return self.amplitude * np.sin(_TWO_PI * np.mod(cycles, 1.0))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python description, for the excitation-plan message.

        Returns
        -------
        dict
        """
        return {
            "kind": "chirp",
            "frequencies": [self.f0, self.f1],
            "amplitudes": [self.amplitude],
            "phases": [0.0],
            "f0": self.f0,
            "f1": self.f1,
            "duration": self.duration,
            "amplitude": self.amplitude,
            "period": self.period,
            "sample_period": self.sample_period,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> LogChirp:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data
            A mapping as :meth:`to_dict` returns.

        Returns
        -------
        LogChirp

        Raises
        ------
        InputDataError
            ``data`` names another kind or lacks a key.
        ConfigurationError
            The values make no valid plan.
        """
        _check_plan_dict(data, "chirp", ("f0", "f1", "duration", "amplitude", "sample_period"),
                         "chirp")
        return cls(float(data["f0"]), float(data["f1"]), float(data["duration"]),
                   float(data["amplitude"]), float(data["sample_period"]))


def plan_from_dict(data: Mapping[str, Any]) -> Multisine | SteppedSine | LogChirp:
    """Rebuild a plan from ``to_dict()`` output, by its ``kind``.

    Parameters
    ----------
    data
        A plan's ``to_dict()``.

    Returns
    -------
    Multisine or SteppedSine or LogChirp

    Raises
    ------
    InputDataError
        An unknown kind, or a key missing.
    ConfigurationError
        The values make no valid plan.
    """
    kinds: dict[str, Any] = {"multisine": Multisine, "stepped_sine": SteppedSine,
                             "chirp": LogChirp}
    kind = data.get("kind")
    if kind not in kinds:
        raise InputDataError(f"plan kind must be one of {', '.join(kinds)}, got {kind!r}")
    return kinds[kind].from_dict(data)


# --------------------------------------------------------------------------- measurement noise
def add_measurement_noise(
    x: npt.ArrayLike,
    snr_db: float,
    rng: np.random.Generator | int | None = None,
    reference_rms: float | None = None,
) -> FloatArray:
    """``x`` plus white Gaussian noise of standard deviation ``rms · 10^(−snr_db/20)``.

    Parameters
    ----------
    x
        The signal.
    snr_db
        Signal-to-noise ratio (dB).
    rng
        A numpy Generator or a seed.
    reference_rms
        The ``rms`` to scale by; None: the RMS of ``x`` itself (give it when noise is added
        block by block, so every block gets the same noise level).

    Returns
    -------
    ndarray
        The noisy signal (a copy of an empty ``x``).

    Raises
    ------
    ConfigurationError
        ``snr_db`` not a real number or NaN, or ``reference_rms`` negative or non-finite.
    """
    arr = np.asarray(x, dtype=float)
    try:
        snr = float(snr_db)
    except (TypeError, ValueError):
        raise ConfigurationError(f"snr_db must be a real number, got {snr_db!r}") from None
    if math.isnan(snr):
        raise ConfigurationError("snr_db must not be NaN")
    if reference_rms is None:
        if arr.size == 0:
            return arr.copy()
        level = math.sqrt(float(np.mean(arr**2)))
    else:
        level = float(reference_rms)
        if not math.isfinite(level) or level < 0:
            raise ConfigurationError(f"reference_rms must be finite and ≥ 0, got {reference_rms!r}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    sigma = level * 10.0 ** (-snr / 20.0)
    return arr + sigma * gen.standard_normal(arr.shape)
